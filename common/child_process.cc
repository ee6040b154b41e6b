#include "common/child_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <thread>

extern char** environ;

namespace aibo {
namespace {

bool IsExecutable(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
         access(path.c_str(), X_OK) == 0;
}

// `binary` itself when it names a path, else the first match in $PATH.
std::optional<std::string> Resolve(const std::string& binary) {
  if (binary.find('/') != std::string::npos) {
    if (IsExecutable(binary)) return binary;
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/local/bin:/usr/bin:/bin";
  size_t from = 0;
  while (from <= dirs.size()) {
    size_t to = dirs.find(':', from);
    if (to == std::string::npos) to = dirs.size();
    const std::string dir = to > from ? dirs.substr(from, to - from) : ".";
    const std::string candidate = dir + "/" + binary;
    if (IsExecutable(candidate)) return candidate;
    from = to + 1;
  }
  return std::nullopt;
}

std::vector<char*> Pointers(std::vector<std::string>& strings) {
  std::vector<char*> p;
  for (std::string& s : strings) p.push_back(s.data());
  p.push_back(nullptr);
  return p;
}

}  // namespace

StatusOr<std::unique_ptr<ChildProcess>> ChildProcess::Start(const std::string& binary,
                                                            ChildOptions options) {
  const std::optional<std::string> path = Resolve(binary);
  if (!path) return NotFoundError("no executable '" + binary + "'");
  std::unique_ptr<ChildProcess> child(new ChildProcess());
  child->name_ = binary.substr(binary.rfind('/') + 1);

  int fds[2] = {-1, -1};
  const bool pipe_stdout = options.stdout_to == ChildOptions::Stdout::kPipe;
  if (pipe_stdout && pipe2(fds, O_CLOEXEC) != 0) {
    return InternalError("pipe for " + binary + ": " + std::strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  if (!options.stderr_path.empty()) {
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, options.stderr_path.c_str(),
                                     O_WRONLY | O_CREAT | O_APPEND, 0644);
  }
  if (pipe_stdout) {
    // dup2 clears O_CLOEXEC on the child's stdout; both pipe ends close at exec.
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  } else if (options.stdout_to == ChildOptions::Stdout::kWithStderr) {
    posix_spawn_file_actions_adddup2(&actions, STDERR_FILENO, STDOUT_FILENO);
  } else if (options.stdout_to == ChildOptions::Stdout::kFile) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, options.stdout_path.c_str(),
                                     O_WRONLY | O_CREAT | O_APPEND, 0644);
  }
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);

  std::vector<std::string> argv_strings = std::move(options.args);
  argv_strings.insert(argv_strings.begin(), binary);
  std::vector<char*> argv = Pointers(argv_strings);
  std::vector<char*> envp;
  if (options.environment) envp = Pointers(*options.environment);
  const int rc = posix_spawn(&child->pid_, path->c_str(), &actions, &attr, argv.data(),
                             options.environment ? envp.data() : environ);
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&actions);
  if (pipe_stdout) {
    close(fds[1]);
    child->out_fd_ = fds[0];
  }
  if (rc != 0) {
    child->pid_ = -1;
    return InternalError("cannot start " + binary + ": " + std::strerror(rc));
  }
  return child;
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !exited_) {
    kill(pid_, SIGKILL);
    Reap(true);
  }
  if (out_fd_ >= 0) close(out_fd_);
}

StatusOr<std::string> ChildProcess::ReadLine(std::chrono::milliseconds timeout) {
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
    if (r <= 0) continue;  // EINTR, or the deadline (checked above)
    char chunk[512];
    const ssize_t n = read(out_fd_, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return UnavailableError(name_ + " closed its stdout (it exited)");
    buf_.append(chunk, static_cast<size_t>(n));
  }
}

void ChildProcess::Reap(bool block) {
  if (exited_ || pid_ <= 0) return;
  int status = 0;
  pid_t r;
  do {
    r = waitpid(pid_, &status, block ? 0 : WNOHANG);
  } while (r < 0 && errno == EINTR);
  if (r != pid_) return;
  exited_ = true;
  exit_code_ = WIFEXITED(status)     ? WEXITSTATUS(status)
               : WIFSIGNALED(status) ? -WTERMSIG(status)
                                     : -1000;
}

void ChildProcess::Signal(int sig) {
  Reap(false);
  if (pid_ > 0 && !exited_) kill(pid_, sig);
}

int ChildProcess::Wait() {
  Reap(true);
  return exit_code_;
}

bool ChildProcess::Running() {
  Reap(false);
  return pid_ > 0 && !exited_;
}

int ChildProcess::Stop(std::chrono::milliseconds grace) {
  if (!Running()) return exit_code_;
  kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!Running()) return exit_code_;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid_, SIGKILL);
  return Wait();
}

}  // namespace aibo
