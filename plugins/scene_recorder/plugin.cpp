#include "tpsc/sdk/plugin.h"

#include "recorder.h"

TPSC_PLUGIN("tpsc_scene_recorder", "1.0.0", registry) {
  registry.add(tpsc::scene_recorder::SceneRecorder::info());
}
