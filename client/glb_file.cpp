#include "client/glb_file.h"

#include "client/bvh_text.h"
#include "model/data/bvh.h"
#include "model/data/gltf.h"

namespace motion::client {

std::string glb_file(const v1::Skeleton& skeleton, const std::vector<float>& values, double fps,
                     const DataSources& sources) {
  // Through BVH text: the one reader of the skeleton's hierarchy, whatever its unit.
  const Motion motion = parse_bvh(bvh_text(skeleton.bvh_hierarchy(), skeleton.channel_names_size(),
                                           values, fps),
                                  "stream", skeleton.unit_metres());
  GltfOptions options;
  for (const auto& s : sources)
    options.data_sources.push_back({s.release(), s.dataset(), s.licence(), s.commercial_use(),
                                    s.attribution(), s.description()});
  options.animation_name = "stream";
  return write_glb(motion, options);
}

}  // namespace motion::client
