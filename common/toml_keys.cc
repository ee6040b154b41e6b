#include "common/toml_keys.h"

#include <algorithm>
#include <string>

#include "common/quote.h"

namespace aibo {

Status CheckKnownKeys(const toml::table& t, std::string_view where,
                      std::span<const std::string_view> known) {
  for (const auto& [key, node] : t) {
    if (std::find(known.begin(), known.end(), key.str()) != known.end()) continue;
    std::string list;
    for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
    const std::string name = where.empty()
                                 ? std::string(key.str())
                                 : std::string(where) + "." + std::string(key.str());
    return InvalidArgumentError(
        "line " + std::to_string(key.source().begin.line) + ": unknown key '" +
        QuoteForError(name) + "' (known " +
        (where.empty() ? "at the top" : "in [" + std::string(where) + "]") + ": " + list +
        ")");
  }
  return Status::Ok();
}

Status CheckKnownKeys(const toml::table& t, std::string_view where,
                      std::initializer_list<std::string_view> known) {
  return CheckKnownKeys(t, where,
                        std::span<const std::string_view>(known.begin(), known.size()));
}

StatusOr<const toml::table*> KnownSection(const toml::table& root, std::string_view name,
                                          std::initializer_list<std::string_view> known) {
  const toml::node* node = root.get(name);
  if (node == nullptr) return static_cast<const toml::table*>(nullptr);
  const toml::table* t = node->as_table();
  if (t == nullptr) {
    return InvalidArgumentError("line " + std::to_string(node->source().begin.line) +
                                ": '" + std::string(name) + "' must be a table");
  }
  AIBO_RETURN_IF_ERROR(CheckKnownKeys(*t, name, known));
  return t;
}

}  // namespace aibo
