// Global pose detection (docs/detection.md): finds the tracked object in a whole scene without a
// prior pose, for a filter's start (init: detect / auto) and for re-detection after the track was
// lost. Held by a filter as its `detector` parameter, like the likelihood model, so that swapping
// the method is one line of YAML; `tpsc detect` runs one on a single frame.
#pragma once

#include <string>
#include <vector>

#include "tpsc/sdk/component.h"
#include "tpsc/sdk/types.h"

namespace tpsc::sdk {

// One candidate pose of the model in the scene.
struct PoseHypothesis {
  Pose world_from_object;
  // Verification score in [0, 1], higher is better: comparable between the hypotheses of one
  // call (and, for one detector type, between calls), not between detector types.
  double score = 0.0;
  // The share of the model's visible surface points with a matching scene point (position within
  // the detector's inlier radius, normals agreeing), in [0, 1].
  double inlier_share = 0.0;
  std::string cue;  // what produced it, for logs and `tpsc detect`: "support+cylinder", "fpfh"...
};

class PoseDetector : public Component {
 public:
  // The object to look for; called before the first detect() and whenever the model changes.
  virtual void set_model(const ObjectModel& model) = 0;
  // Up to `top_k` hypotheses, best first, for the object in `scene` (world frame; normals when
  // the scene has them, colours optional). `primitives` are the scene's primitives (the support
  // plane labelled "support") when a detector stage found them, else null; a detector that needs
  // them detects its own. No hypothesis (an empty vector) when the object is not found: that is
  // a result, not an error. Throws std::runtime_error only for failures (no model set).
  virtual std::vector<PoseHypothesis> detect(const PointCloud& scene,
                                             const PrimitiveSet* primitives, int top_k) = 0;
};

}  // namespace tpsc::sdk
