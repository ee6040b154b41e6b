#include "clients/dash/dash_model.h"

#include <cstdio>

namespace aibo::dash {

DashModel::DashModel(DashModelOptions options) : options_(options) {}

std::string DashModel::Envelope(std::string_view kind, const std::string& json) {
  std::string out = "{\"type\":";
  out += JsonQuote(kind);
  out += ",\"data\":";
  out += json;
  out += '}';
  return out;
}

void DashModel::Set(std::string_view kind, std::string json) {
  std::string message = Envelope(kind, json);
  {
    MutexLock lock(&mu_);
    auto it = latest_.find(kind);
    if (it == latest_.end()) {
      latest_.emplace(std::string(kind), std::move(json));
    } else {
      it->second = std::move(json);
    }
  }
  if (options_.fan_out) options_.fan_out->Publish(std::move(message));
}

void DashModel::Append(std::string_view kind, std::string json) {
  std::string message = Envelope(kind, json);
  {
    MutexLock lock(&mu_);
    auto it = lists_.find(kind);
    if (it == lists_.end())
      it = lists_.emplace(std::string(kind), std::deque<std::string>{}).first;
    it->second.push_back(std::move(json));
    while (it->second.size() > options_.recent_limit) it->second.pop_front();
  }
  if (options_.fan_out) options_.fan_out->Publish(std::move(message));
}

void DashModel::Publish(std::string_view kind, const std::string& json) {
  if (options_.fan_out) options_.fan_out->Publish(Envelope(kind, json));
}

std::string DashModel::Snapshot() const {
  MutexLock lock(&mu_);
  std::string out = "{";
  bool first = true;
  for (const auto& [kind, json] : latest_) {
    if (!first) out += ',';
    first = false;
    out += JsonQuote(kind);
    out += ':';
    out += json;
  }
  for (const auto& [kind, entries] : lists_) {
    if (!first) out += ',';
    first = false;
    out += JsonQuote(kind);
    out += ":[";
    for (size_t i = 0; i < entries.size(); ++i) {
      if (i > 0) out += ',';
      out += entries[i];
    }
    out += ']';
  }
  out += '}';
  return out;
}

std::string DashModel::Get(std::string_view kind) const {
  MutexLock lock(&mu_);
  auto it = latest_.find(kind);
  return it == latest_.end() ? "null" : it->second;
}

std::string JsonQuote(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

}  // namespace aibo::dash
