#include "clients/teacher/condition.h"

#include <algorithm>
#include <cctype>
#include <charconv>

namespace aibo::teacher {
namespace {

std::vector<std::string> Tokenize(std::string_view s) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < s.size()) {
    const char c = s[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' ||
               c == '-' || c == '+') {
      size_t j = i + 1;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) ||
                              s[j] == '_' || s[j] == '.')) {
        ++j;
      }
      out.emplace_back(s.substr(i, j - i));
      i = j;
    } else if (c == '=' || c == '!' || c == '<' || c == '>') {
      size_t j = i + 1;
      if (j < s.size() && s[j] == '=') ++j;
      out.emplace_back(s.substr(i, j - i));
      i = j;
    } else {
      out.emplace_back(1, c);
      ++i;
    }
  }
  return out;
}

}  // namespace

const std::vector<std::string>& KnownVariables() {
  static const std::vector<std::string> kNames = {
      "Distance",    "Pink_Ball", "Pink_Ball_D", "Pink_Ball_H", "Pink_Ball_V",
      "Head_Pan",    "Head_Tilt", "Brightness",  "Hour",        "AU_Voice",
      "AU_Voice_ID", "Head_Pat",  "Head_Hit",    "Back_ON",     "Wait"};
  return kNames;
}

StatusOr<Condition> Condition::Parse(std::string_view text) {
  Condition c;
  c.text_ = std::string(text);
  const std::vector<std::string> tokens = Tokenize(text);
  auto fail = [&](const std::string& what) {
    return InvalidArgumentError("condition '" + std::string(text) + "': " + what);
  };
  if (tokens.empty()) return fail("empty");
  std::vector<Term> conjunction;
  size_t i = 0;
  while (true) {
    Term t;
    if (i < tokens.size() && tokens[i] == "not") {
      t.negated = true;
      ++i;
    }
    if (i >= tokens.size()) return fail("expected a variable at the end");
    t.variable = tokens[i++];
    const auto& known = KnownVariables();
    if (std::find(known.begin(), known.end(), t.variable) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      return fail("unknown variable '" + t.variable + "' (one of " + list + ")");
    }
    if (i < tokens.size() && tokens[i] != "and" && tokens[i] != "or") {
      const std::string& op = tokens[i++];
      if (op == "==")
        t.op = Op::kEq;
      else if (op == "!=")
        t.op = Op::kNe;
      else if (op == "<")
        t.op = Op::kLt;
      else if (op == "<=")
        t.op = Op::kLe;
      else if (op == ">")
        t.op = Op::kGt;
      else if (op == ">=")
        t.op = Op::kGe;
      else
        return fail("unknown operator '" + op + "' after " + t.variable);
      if (i >= tokens.size()) return fail("expected a number after '" + op + "'");
      const std::string& num = tokens[i++];
      const char* b = num.data() + (num[0] == '+' ? 1 : 0);
      const auto r = std::from_chars(b, num.data() + num.size(), t.value);
      if (r.ec != std::errc() || r.ptr != num.data() + num.size()) {
        return fail("'" + num + "' is not a number");
      }
    }
    conjunction.push_back(t);
    if (i >= tokens.size()) break;
    if (tokens[i] == "and") {
      ++i;
    } else if (tokens[i] == "or") {
      ++i;
      c.any_of_.push_back(std::move(conjunction));
      conjunction.clear();
    } else {
      return fail("expected 'and' or 'or', got '" + tokens[i] + "'");
    }
  }
  c.any_of_.push_back(std::move(conjunction));
  return c;
}

bool Condition::Holds(const Senses& senses) const {
  if (any_of_.empty()) return true;
  for (const auto& conjunction : any_of_) {
    bool all = true;
    for (const Term& t : conjunction) {
      const auto it = senses.find(t.variable);
      bool v = false;
      if (it != senses.end()) {
        const double x = it->second;
        switch (t.op) {
          case Op::kEq:
            v = x == t.value;
            break;
          case Op::kNe:
            v = x != t.value;
            break;
          case Op::kLt:
            v = x < t.value;
            break;
          case Op::kLe:
            v = x <= t.value;
            break;
          case Op::kGt:
            v = x > t.value;
            break;
          case Op::kGe:
            v = x >= t.value;
            break;
          case Op::kTrue:
            v = x != 0.0;
            break;
        }
      }
      if (t.negated) v = !v;
      if (!v) {
        all = false;
        break;
      }
    }
    if (all) return true;
  }
  return false;
}

}  // namespace aibo::teacher
