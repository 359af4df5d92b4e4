// libFuzzer: ASF text -> parse_asf and the skeleton it converts to.
#include <cstdint>
#include <string>

#include "model/data/asf_amc.h"
#include "model/data/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const motion::Asf asf = motion::parse_asf(text, "fuzz.asf");
    motion::asf_skeleton(asf);
    motion::parse_amc(asf, "1\n", "one-frame.amc");
  } catch (const motion::ParseError&) {
  }
  return 0;
}
