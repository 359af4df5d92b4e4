#pragma once
// glTF 2.0 binary (.glb) output of a motion: the skeleton as a skin's joints (one node per
// joint, its OFFSET as the node's rest translation), a small bone mesh bound to them so that a
// viewer shows the character, and one animation whose channels are every joint's rotation and
// the translations of the joints that have position channels (the root's). glTF is y up, in
// metres, facing +z: the motion's lengths are scaled by skeleton.unit_metres; its axes are
// taken as they are (the model's own are glTF's).
#include <string>
#include <vector>

#include "model/data/data_licence.h"
#include "model/data/skeleton.h"

namespace motion {

struct GltfOptions {
  // What the motion's model was trained on: asset.copyright says it in words (licence_notice),
  // asset.extras carries it as data (data_sources, commercial_use); none: neither.
  std::vector<DataSource> data_sources;
  std::string generator = "motion-synthesis";
  std::string animation_name = "motion";
};

// The .glb file's bytes. Throws InvalidArgument for a motion without frames or joints, or with
// more joints than a 16-bit joint index holds.
std::string write_glb(const Motion& motion, const GltfOptions& options = {});

}  // namespace motion
