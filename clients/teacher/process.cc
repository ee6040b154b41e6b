#include "clients/teacher/process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <thread>

extern char** environ;

namespace aibo::teacher {

StatusOr<std::unique_ptr<Process>> Process::Start(const std::string& binary,
                                                  const std::vector<std::string>& args,
                                                  bool pipe_stdout,
                                                  const std::string& log_path) {
  struct stat st {};
  if (stat(binary.c_str(), &st) != 0 || !(st.st_mode & S_IXUSR)) {
    return NotFoundError("no executable '" + binary + "' (build it, or pass its path)");
  }
  std::unique_ptr<Process> p(new Process());
  p->name_ = binary.substr(binary.rfind('/') + 1);
  int fds[2] = {-1, -1};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log_path.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (pipe_stdout) {
    if (pipe(fds) != 0) return InternalError("pipe: " + std::to_string(errno));
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
  } else {
    posix_spawn_file_actions_adddup2(&actions, STDERR_FILENO, STDOUT_FILENO);
  }
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<std::string> all = args;
  all.insert(all.begin(), binary);
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The child starts with no signals blocked, whatever this thread blocks.
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
  const int rc =
      posix_spawn(&p->pid_, binary.c_str(), &actions, &attr, argv.data(), environ);
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&actions);
  if (pipe_stdout) {
    close(fds[1]);
    p->out_fd_ = fds[0];
  }
  if (rc != 0) {
    p->pid_ = -1;
    return InternalError("cannot start " + binary + ": error " + std::to_string(rc));
  }
  return p;
}

Process::~Process() {
  if (pid_ > 0 && !exited_) {
    kill(pid_, SIGKILL);
    Reap(true);
  }
  if (out_fd_ >= 0) close(out_fd_);
}

StatusOr<std::string> Process::ReadLine(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const size_t nl = buf_.find('\n');
    if (nl != std::string::npos) {
      std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      return line;
    }
    if (out_fd_ < 0) return UnavailableError(name_ + ": stdout is not piped");
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      return DeadlineExceededError(name_ + " printed no line within " +
                                   std::to_string(timeout.count()) + " ms");
    }
    pollfd p{out_fd_, POLLIN, 0};
    const int r = poll(&p, 1, static_cast<int>(left.count()));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    char chunk[512];
    const ssize_t n = read(out_fd_, chunk, sizeof chunk);
    if (n <= 0) return UnavailableError(name_ + " exited before printing its address");
    buf_.append(chunk, static_cast<size_t>(n));
  }
}

int Process::Reap(bool block) {
  if (exited_ || pid_ <= 0) return exit_code_;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, block ? 0 : WNOHANG);
  if (r == pid_) {
    exited_ = true;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status)
                                   : (WIFSIGNALED(status) ? -WTERMSIG(status) : -1000);
  }
  return exit_code_;
}

bool Process::Running() {
  Reap(false);
  return pid_ > 0 && !exited_;
}

int Process::Stop(std::chrono::milliseconds grace) {
  if (pid_ <= 0) return -1000;
  if (!Running()) return exit_code_;
  kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!Running()) return exit_code_;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid_, SIGKILL);
  return Reap(true);
}

StatusOr<int> WaitForPortFile(const std::string& path, std::chrono::milliseconds timeout,
                              Process* owner) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(path);
    int port = 0;
    if (in >> port && port > 0) return port;
    if (owner != nullptr && !owner->Running()) {
      return UnavailableError(owner->name() + " exited before serving (see its log)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return DeadlineExceededError("no port in '" + path + "' within " +
                               std::to_string(timeout.count()) + " ms");
}

}  // namespace aibo::teacher
