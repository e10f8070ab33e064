#include "dln/navstack/recovery_sequence.hpp"

#include <utility>

#include "dln/navstack/types.hpp"

namespace dln::navstack {

namespace {
constexpr RecoveryBehaviour kAll[] = {RecoveryBehaviour::Escape, RecoveryBehaviour::Replan, RecoveryBehaviour::Clear,
                                      RecoveryBehaviour::BackUp, RecoveryBehaviour::Spin,   RecoveryBehaviour::Wait};

std::string trimmed(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}
}  // namespace

const char* behaviourName(RecoveryBehaviour b) {
  switch (b) {
    case RecoveryBehaviour::Escape: return "escape";
    case RecoveryBehaviour::Replan: return "replan";
    case RecoveryBehaviour::Clear: return "clear";
    case RecoveryBehaviour::BackUp: return "backup";
    case RecoveryBehaviour::Spin: return "spin";
    case RecoveryBehaviour::Wait: return "wait";
  }
  return "?";
}

std::vector<RecoveryBehaviour> parseRecoverySequence(const std::string& text) {
  std::vector<RecoveryBehaviour> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string name = trimmed(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    bool known = false;
    for (const RecoveryBehaviour b : kAll)
      if (name == behaviourName(b)) {
        out.push_back(b);
        known = true;
      }
    if (!known)
      throw ConfigError("dwa: unknown recovery behaviour '" + name +
                        "' in recovery_sequence (known: escape, replan, clear, backup, spin, wait)");
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

RecoverySequence::RecoverySequence(std::vector<RecoveryBehaviour> behaviours) : behaviours_(std::move(behaviours)) {
  if (behaviours_.empty()) throw ConfigError("dwa: recovery_sequence is empty");
}

RecoveryBehaviour RecoverySequence::next() {
  const RecoveryBehaviour b = behaviours_[index_];
  index_ = (index_ + 1) % behaviours_.size();
  return b;
}

}  // namespace dln::navstack
