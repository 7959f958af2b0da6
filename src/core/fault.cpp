#include "pinna/fault.hpp"

#include <cstdlib>
#include <new>
#include <string>

namespace pinna {

bool faultRequested(std::string_view stage, std::string_view kind) {
  const char* v = std::getenv("PINNA_FAULT");
  if (!v) return false;
  std::string_view s(v);
  return s.size() == stage.size() + 1 + kind.size() && s.substr(0, stage.size()) == stage &&
         s[stage.size()] == ':' && s.substr(stage.size() + 1) == kind;
}

void injectAllocFault(std::string_view stage) {
  if (faultRequested(stage, "alloc")) throw std::bad_alloc();
}

}  // namespace pinna
