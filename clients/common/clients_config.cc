#include "clients/common/clients_config.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "common/quote.h"

namespace aibo::clients {
namespace {

namespace fs = std::filesystem;

constexpr char kContextKeys[] = "addr, tls, ca_file, cert, key, token_file";

std::string At(const std::string& path, const toml::node& n) {
  return path + ":" + std::to_string(n.source().begin.line);
}

Status KeyError(const std::string& path, const toml::node& n, const std::string& key,
                const std::string& what) {
  return InvalidArgumentError(At(path, n) + ": " + key + ": " + what);
}

// A path value, made absolute against the file's directory.
std::string Resolve(const std::string& file, const std::string& value) {
  if (value.empty() || fs::path(value).is_absolute()) return value;
  return (fs::path(file).parent_path() / value).lexically_normal().string();
}

StatusOr<ClientsContext> ParseContext(const std::string& path, const std::string& name,
                                      const toml::table& t) {
  ClientsContext c;
  for (const auto& [k, v] : t) {
    const std::string key(k.str());
    const std::string where = "contexts." + name + "." + key;
    if (key == "tls") {
      if (!v.is_boolean()) {
        return KeyError(path, v, where, "expected true or false");
      }
      c.tls = v.as_boolean()->get();
      continue;
    }
    std::optional<std::string>* field = key == "addr"         ? &c.addr
                                        : key == "ca_file"    ? &c.ca_file
                                        : key == "cert"       ? &c.cert
                                        : key == "key"        ? &c.key
                                        : key == "token_file" ? &c.token_file
                                                              : nullptr;
    if (field == nullptr) {
      return KeyError(path, v, "contexts." + name + "." + QuoteForError(key),
                      std::string("unknown key (a context has ") + kContextKeys + ")");
    }
    if (!v.is_string()) return KeyError(path, v, where, "expected a string");
    const std::string value = v.as_string()->get();
    *field = key == "addr" ? value : Resolve(path, value);
  }
  return c;
}

Status WriteFileAtomically(const std::string& path, const std::string& text) {
  const fs::path dir = fs::path(path).parent_path();
  std::error_code ec;
  if (!dir.empty()) fs::create_directories(dir, ec);
  struct stat st {};
  const mode_t mode = stat(path.c_str(), &st) == 0 ? (st.st_mode & 07777) : 0600;
  const std::string tmp = path + ".tmp";
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  const auto failed = [&](const char* what) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) close(fd);
    unlink(tmp.c_str());
    return InternalError(std::string("cannot ") + what + " '" + tmp + "' (" + why +
                         "); '" + path + "' is left as it was");
  };
  if (fd < 0) return failed("create");
  if (fchmod(fd, mode) != 0) return failed("set the mode of");
  if (write(fd, text.data(), text.size()) != static_cast<ssize_t>(text.size()) ||
      fsync(fd) != 0) {
    return failed("write");
  }
  if (close(fd) != 0) {
    errno = EIO;
    return failed("close");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    unlink(tmp.c_str());
    return InternalError("cannot replace '" + path + "' (" + why + ")");
  }
  return Status::Ok();
}

// A TOML basic string.
std::string Quoted(const std::string& s) {
  std::string q = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') q += '\\';
    q += ch;
  }
  return q + "\"";
}

bool IsCurrentContextLine(const std::string& line) {
  const size_t k = line.find_first_not_of(" \t");
  if (k == std::string::npos || line.compare(k, 15, "current_context") != 0) return false;
  const size_t eq = line.find_first_not_of(" \t", k + 15);
  return eq != std::string::npos && line[eq] == '=';
}

bool IsTableHeader(const std::string& line) {
  const size_t k = line.find_first_not_of(" \t");
  return k != std::string::npos && line[k] == '[';
}

}  // namespace

std::string ClientsConfigPath(const Getenv& getenv) {
  if (auto p = getenv("AIBO_CLIENTS_CONFIG")) return *p;
  if (auto x = getenv("XDG_CONFIG_HOME")) return *x + "/aibo-learn/clients.toml";
  if (auto h = getenv("HOME")) return *h + "/.config/aibo-learn/clients.toml";
  return "";
}

StatusOr<ClientsConfig> ParseClientsConfig(std::string_view text,
                                           const std::string& path) {
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    return InvalidArgumentError(path + ":" + std::to_string(e.source().begin.line) +
                                ": " + std::string(e.description()));
  }
  ClientsConfig config;
  config.path = path;
  config.exists = true;
  for (const auto& [k, v] : root) {
    const std::string key(k.str());
    if (key == "current_context") {
      if (!v.is_string()) return KeyError(path, v, key, "expected a string");
      config.current_context = v.as_string()->get();
    } else if (key == "contexts") {
      const toml::table* contexts = v.as_table();
      if (contexts == nullptr) {
        return KeyError(path, v, key, "expected tables [contexts.NAME]");
      }
      for (const auto& [name, body] : *contexts) {
        const std::string n(name.str());
        const toml::table* t = body.as_table();
        if (t == nullptr) {
          return KeyError(path, body, "contexts." + QuoteForError(n),
                          "expected a table [contexts.NAME]");
        }
        AIBO_ASSIGN_OR_RETURN(config.contexts[n], ParseContext(path, n, *t));
      }
    } else {
      return KeyError(path, v, QuoteForError(key),
                      "unknown key (the file has current_context and [contexts.NAME] "
                      "tables)");
    }
  }
  if (!config.current_context.empty() &&
      config.contexts.count(config.current_context) == 0) {
    return InvalidArgumentError(path + ": current_context: no context " +
                                QuoteForError(config.current_context) +
                                " in the file (run aiboctl config view)");
  }
  return config;
}

StatusOr<ClientsConfig> LoadClientsConfig(const std::string& path) {
  ClientsConfig config;
  config.path = path;
  std::error_code ec;
  if (path.empty() || !fs::exists(path, ec)) return config;
  std::ifstream in(path);
  if (!in) return NotFoundError("cannot read the clients' config file '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return ParseClientsConfig(text.str(), path);
}

Status UseClientsContext(const std::string& path, const std::string& name) {
  if (path.empty()) {
    return InvalidArgumentError(
        "no clients' config file: set AIBO_CLIENTS_CONFIG, XDG_CONFIG_HOME or HOME");
  }
  AIBO_ASSIGN_OR_RETURN(const ClientsConfig config, LoadClientsConfig(path));
  const std::string line = "current_context = " + Quoted(name);
  if (!config.exists) {
    return WriteFileAtomically(path, line + "\n\n[contexts." + Quoted(name) + "]\n");
  }
  if (config.contexts.count(name) == 0) {
    return InvalidArgumentError(path + ": no context " + QuoteForError(name) +
                                " (run aiboctl config view)");
  }
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  bool replaced = false;
  for (std::string& l : lines) {
    if (IsTableHeader(l)) break;
    if (IsCurrentContextLine(l)) {
      l = line;
      replaced = true;
      break;
    }
  }
  if (!replaced) lines.insert(lines.begin(), line);
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  // A file this cannot rewrite safely (a multi-line value) is left alone.
  if (auto check = ParseClientsConfig(text, path);
      !check.ok() || check->current_context != name) {
    return InvalidArgumentError(path +
                                ": cannot rewrite its current_context line; edit it by "
                                "hand to current_context = " +
                                Quoted(name));
  }
  return WriteFileAtomically(path, text);
}

}  // namespace aibo::clients
