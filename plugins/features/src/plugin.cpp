// Plugin tpsc_features: the local-feature global pose detector as an sdk::PoseDetector.
#include "tpsc/sdk/plugin.h"

#include "tpsc/features/detector.h"

TPSC_PLUGIN("tpsc_features", "1.0.0", registry) {
  tpsc::sdk::ComponentInfo i;
  i.type = "tpsc.pose_detector.features";
  i.kind = tpsc::sdk::ComponentKind::PoseDetector;
  i.description =
      "global pose from local features (FPFH + prerejective RANSAC) per cluster "
      "above the support, ranked by the shared verifier; for objects without large primitives";
  i.params = tpsc::features::detector_params();
  i.factory = tpsc::sdk::make_component<tpsc::features::FeatureDetector>;
  registry.add(std::move(i));
}
