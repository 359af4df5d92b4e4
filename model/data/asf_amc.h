#pragma once
#include <string>

#include "model/data/skeleton.h"

namespace motion {

// Reads an ASF skeleton and an AMC motion on it (CMU's own format) into the same skeleton +
// motion representation BVH gives: offsets from direction*length, ASF axis frames folded into
// local rotations. Throws ParseError naming file and line.
Motion read_asf_amc(const std::string& asf_path, const std::string& amc_path);
Motion parse_asf_amc(const std::string& asf_text, const std::string& asf_name,
                     const std::string& amc_text, const std::string& amc_name);

}  // namespace motion
