#include "storage/export.h"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <unordered_set>
#include <vector>

#include "storage/config_codec.h"

namespace aibo::storage {
namespace {

using nlohmann::json;

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

StatusOr<std::unordered_set<uint64_t>> Deleted(const Store& store) {
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store.Episodes());
  std::unordered_set<uint64_t> out;
  for (const EpisodeInfo& e : episodes) {
    if (e.deleted) out.insert(e.id);
  }
  return out;
}

json RecordToJson(const LogRecord& r, const learning::LearnerConfig& config) {
  json j;
  j["type"] = "record";
  j["seq"] = r.seq;
  j["kind"] = RecordKindName(r.kind);
  j["episode"] = r.episode;
  j["step"] = r.step;
  j["time_us"] = r.time_micros;
  switch (r.kind) {
    case RecordKind::kFrame: {
      json raw = json::object();
      for (size_t i = 0; i < r.raw.size() && i < config.sensors.size(); ++i) {
        raw[config.sensors[i].name] = r.raw[i];
      }
      j["raw"] = raw;
      j["transition"] = r.transition;
      j["previous"] = r.previous;
      j["state"] = r.state;
      if (r.transition) {
        j["action"] = learning::ActionName(r.action);
        j["source"] = learning::ActionSourceName(r.source);
      }
      j["reward"] = r.reward;
      j["reward_kind"] = learning::RewardKindName(r.reward_kind);
      j["final"] = r.final;
      if (r.final) j["outcome"] = learning::OutcomeName(r.outcome);
      break;
    }
    case RecordKind::kAct:
      j["action"] = learning::ActionName(r.action);
      j["source"] = learning::ActionSourceName(r.source);
      if (!r.probabilities.empty()) j["probabilities"] = r.probabilities;
      break;
    case RecordKind::kPraise:
    case RecordKind::kScold:
    case RecordKind::kEndEpisode:
      j["outcome"] = learning::OutcomeName(r.outcome);
      if (r.target != 0) j["reward_entry"] = r.target;
      break;
    case RecordKind::kJudgeEnding:
      j["outcome"] = learning::OutcomeName(r.outcome);
      j["judged_episode"] = r.target;
      break;
    case RecordKind::kRemoveRewardEntry:
      j["reward_entry"] = r.target;
      j["anchor_seq"] = r.anchor_seq;
      break;
    case RecordKind::kDeleteEpisode:
      j["deleted_episode"] = r.target;
      break;
    case RecordKind::kInterrupt:
      break;
    case RecordKind::kSetParams:
      j["params"] = r.payload;
      break;
    case RecordKind::kDream:
      j["dream"] = r.payload;
      j["dreamt_over_seq"] = r.target;
      break;
  }
  return j;
}

template <typename T, typename F>
StatusOr<T> ByName(const std::string& name, int count, F name_of, const char* what) {
  for (int i = 0; i < count; ++i) {
    if (name_of(static_cast<T>(i)) == name) return static_cast<T>(i);
  }
  return InvalidArgumentError(std::string("unknown ") + what + " '" + name + "'");
}

StatusOr<LogRecord> RecordFromJson(const json& j, const learning::LearnerConfig& config) {
  LogRecord r;
  r.seq = j.at("seq").get<uint64_t>();
  AIBO_ASSIGN_OR_RETURN(r.kind, RecordKindFromName(j.at("kind").get<std::string>()));
  r.episode = j.at("episode").get<uint64_t>();
  r.step = j.at("step").get<uint32_t>();
  r.time_micros = j.at("time_us").get<int64_t>();
  if (j.contains("raw")) {
    const json& raw = j.at("raw");
    for (const learning::SensorSpec& s : config.sensors) {
      if (!raw.contains(s.name)) {
        return InvalidArgumentError("record " + std::to_string(r.seq) +
                                    " has no value for " + s.name);
      }
      r.raw.push_back(raw.at(s.name).get<double>());
    }
  }
  if (j.contains("transition")) r.transition = j.at("transition").get<bool>();
  if (j.contains("previous")) r.previous = j.at("previous").get<uint64_t>();
  if (j.contains("state")) r.state = j.at("state").get<uint64_t>();
  if (j.contains("reward")) r.reward = j.at("reward").get<double>();
  if (j.contains("reward_kind")) {
    AIBO_ASSIGN_OR_RETURN(r.reward_kind, (ByName<learning::RewardKind>(
                                             j.at("reward_kind").get<std::string>(), 4,
                                             learning::RewardKindName, "reward kind")));
  }
  if (j.contains("final")) r.final = j.at("final").get<bool>();
  if (j.contains("action")) {
    AIBO_ASSIGN_OR_RETURN(r.action,
                          learning::ActionFromName(j.at("action").get<std::string>()));
  }
  if (j.contains("source")) {
    AIBO_ASSIGN_OR_RETURN(r.source, (ByName<learning::ActionSource>(
                                        j.at("source").get<std::string>(), 3,
                                        learning::ActionSourceName, "action source")));
  }
  if (j.contains("probabilities"))
    r.probabilities = j.at("probabilities").get<std::vector<float>>();
  if (j.contains("outcome")) {
    AIBO_ASSIGN_OR_RETURN(
        r.outcome, (ByName<learning::Outcome>(j.at("outcome").get<std::string>(), 4,
                                              learning::OutcomeName, "outcome")));
  }
  if (j.contains("reward_entry")) r.target = j.at("reward_entry").get<uint64_t>();
  if (j.contains("deleted_episode")) r.target = j.at("deleted_episode").get<uint64_t>();
  if (j.contains("anchor_seq")) r.anchor_seq = j.at("anchor_seq").get<uint64_t>();
  if (j.contains("params")) r.payload = j.at("params").get<std::string>();
  if (j.contains("dream")) r.payload = j.at("dream").get<std::string>();
  if (j.contains("dreamt_over_seq")) r.target = j.at("dreamt_over_seq").get<uint64_t>();
  if (j.contains("judged_episode")) r.target = j.at("judged_episode").get<uint64_t>();
  return r;
}

Status ExportJsonlFrom(const Store& store, std::ostream* out,
                       const ExportOptions& options) {
  AIBO_ASSIGN_OR_RETURN(std::unordered_set<uint64_t> deleted, Deleted(store));
  json c;
  c["type"] = "config";
  c["hash"] = store.config_hash();
  c["text"] = EncodeConfig(store.config());
  *out << c.dump() << "\n";
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store.Episodes());
  for (const EpisodeInfo& e : episodes) {
    if (e.deleted && !options.include_deleted) continue;
    json j;
    j["type"] = "episode";
    j["id"] = e.id;
    j["start_us"] = e.start_micros;
    j["end_us"] = e.finished ? json(e.end_micros) : json(nullptr);
    j["outcome"] = learning::OutcomeName(e.outcome);
    j["mode"] = e.mode;
    j["transitions"] = e.transitions;
    j["deleted"] = e.deleted;
    *out << j.dump() << "\n";
  }
  const learning::LearnerConfig& config = store.config();
  Status s = store.ReadLog(0, [&](const LogRecord& r) {
    if (!out->good()) return UnavailableError("export stream failed");
    const bool of_deleted =
        (r.in_episode() && deleted.count(r.episode)) ||
        (r.kind == RecordKind::kJudgeEnding && deleted.count(r.target));
    if (of_deleted && !options.include_deleted) {
      // The deletion record stays, so an import re-derives the same learner
      // whether or not the deleted records travel with it.
      return Status::Ok();
    }
    *out << RecordToJson(r, config).dump() << "\n";
    return Status::Ok();
  });
  if (!s.ok()) return s;
  return out->good() ? Status::Ok() : UnavailableError("export stream failed");
}

Status ExportTransitionsCsvFrom(const Store& store, std::ostream* out,
                                const ExportOptions& options) {
  AIBO_ASSIGN_OR_RETURN(std::unordered_set<uint64_t> deleted, Deleted(store));
  const learning::LearnerConfig& config = store.config();
  *out << "seq,episode,step,time_us";
  for (const learning::SensorSpec& s : config.sensors) *out << "," << s.name;
  *out << ",transition,previous,state,action,source,reward,reward_kind,final\n";
  Status s = store.ReadLog(0, [&](const LogRecord& r) {
    // A stream that failed (its reader went away) ends the pass at once.
    if (!out->good()) return UnavailableError("export stream failed");
    if (r.kind != RecordKind::kFrame) return Status::Ok();
    if (deleted.count(r.episode) && !options.include_deleted) return Status::Ok();
    *out << r.seq << "," << r.episode << "," << r.step << "," << r.time_micros;
    for (size_t i = 0; i < config.sensors.size(); ++i) {
      *out << "," << (i < r.raw.size() ? Num(r.raw[i]) : "");
    }
    *out << "," << (r.transition ? 1 : 0) << "," << r.previous << "," << r.state << ","
         << (r.transition ? learning::ActionName(r.action) : "") << ","
         << (r.transition ? learning::ActionSourceName(r.source) : "") << ","
         << Num(r.reward) << "," << learning::RewardKindName(r.reward_kind) << ","
         << (r.final ? 1 : 0) << "\n";
    return Status::Ok();
  });
  if (!s.ok()) return s;
  return out->good() ? Status::Ok() : UnavailableError("export stream failed");
}

Status ExportEpisodesCsvFrom(const Store& store, std::ostream* out,
                             const ExportOptions& options) {
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store.Episodes());
  *out << "episode,start_us,end_us,outcome,mode,transitions,deleted\n";
  for (const EpisodeInfo& e : episodes) {
    if (e.deleted && !options.include_deleted) continue;
    *out << e.id << "," << e.start_micros << ","
         << (e.finished ? std::to_string(e.end_micros) : "") << ","
         << learning::OutcomeName(e.outcome) << "," << e.mode << "," << e.transitions
         << "," << (e.deleted ? 1 : 0) << "\n";
  }
  return out->good() ? Status::Ok() : UnavailableError("export stream failed");
}

}  // namespace

// Each export reads one state of the store, so its episode lines and records
// agree while the writer goes on.
Status ExportJsonl(const Store& store, std::ostream* out, const ExportOptions& options) {
  return store.ReadConsistent(
      [&](const Store& view) { return ExportJsonlFrom(view, out, options); });
}

Status ExportTransitionsCsv(const Store& store, std::ostream* out,
                            const ExportOptions& options) {
  return store.ReadConsistent(
      [&](const Store& view) { return ExportTransitionsCsvFrom(view, out, options); });
}

Status ExportEpisodesCsv(const Store& store, std::ostream* out,
                         const ExportOptions& options) {
  return store.ReadConsistent(
      [&](const Store& view) { return ExportEpisodesCsvFrom(view, out, options); });
}

Status ImportJsonl(std::istream* in, Store* store) {
  if (store->last_seq() != 0) {
    return FailedPreconditionError("import needs an empty store; this one holds " +
                                   std::to_string(store->last_seq()) + " records");
  }
  std::string line;
  uint64_t line_no = 0;
  std::vector<std::future<Status>> acks;
  try {
    while (std::getline(*in, line)) {
      ++line_no;
      if (line.empty()) continue;
      json j = json::parse(line);
      const std::string type = j.at("type").get<std::string>();
      if (type == "config") {
        ConfigDiff d =
            DiffConfigs(j.at("text").get<std::string>(), EncodeConfig(store->config()));
        if (!d.rederivable) {
          return FailedPreconditionError(
              "import: the export's config cannot be re-derived "
              "under this store's: " +
              d.message);
        }
        continue;
      }
      if (type != "record") continue;
      auto r = RecordFromJson(j, store->config());
      if (!r.ok())
        return r.status().WithContext("import line " + std::to_string(line_no));
      uint64_t seq = 0;
      const uint64_t want = r->seq;
      acks.push_back(store->Append(std::move(*r), &seq));
      if (seq != want) {
        (void)store->Flush();
        return InvalidArgumentError("import line " + std::to_string(line_no) +
                                    ": record seq " + std::to_string(want) +
                                    " arrived as " + std::to_string(seq) +
                                    " (records must be complete and in order)");
      }
    }
  } catch (const json::exception& e) {
    (void)store->Flush();
    return InvalidArgumentError("import line " + std::to_string(line_no) + ": " +
                                e.what());
  }
  for (auto& a : acks) AIBO_RETURN_IF_ERROR(a.get());
  return Status::Ok();
}

}  // namespace aibo::storage
