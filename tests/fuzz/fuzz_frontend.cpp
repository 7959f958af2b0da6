// libFuzzer entry point over the front end (see frontend_input.hpp).
#include "frontend_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  pinna::fuzz::runFrontEnd(data, size);
  return 0;
}
