// libFuzzer: AMC text -> parse_amc on CMU subject 07's shipped ASF skeleton.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "model/data/asf_amc.h"
#include "model/data/error.h"
#include "model/data/text_scan.h"

namespace {
const motion::Asf& skeleton() {
  static const motion::Asf asf = [] {
    const std::string path = MOTION_DATA_DIR "/cmu/asfamc/07/07.asf";
    try {
      return motion::parse_asf(motion::read_file(path), path);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz_amc needs %s: %s\n", path.c_str(), e.what());
      std::abort();
    }
  }();
  return asf;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    motion::parse_amc(skeleton(), text, "fuzz.amc");
  } catch (const motion::ParseError&) {
  }
  return 0;
}
