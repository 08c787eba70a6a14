// Fuzz target: the model file parser of the model plugin, tpsc::model::parse_model() (the text
// loader behind load_model_file and the `tpsc.source.model` node; plugins/model/src/model.cpp), which
// also finalizes the model (surface sample, symmetry). Every failure must be a ModelError with a
// one-line message; any other exception is a finding.
//
// `surface: {file: F}` is read relative to a private directory holding one small cloud, s.pcd:
// inputs naming any other path (one with a '/') are skipped so that the fuzzer never reads the
// machine's files.
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "fuzz_util.h"
#include "tpsc/model/model.h"

namespace {

const std::string& base_dir() {
  static const std::string dir = [] {
    tpsc::fuzz::enter_temp_dir();
    std::ofstream("s.pcd")
        << "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 1\n"
           "POINTS 4\nDATA ascii\n0 0 0\n0.1 0 0\n0 0.1 0\n0 0 0.1\n";
    return std::string(".");
  }();
  return dir;
}

// True when the text names a surface file other than a plain name in base_dir().
bool names_foreign_file(const std::string& text) {
  try {
    const YAML::Node root = YAML::Load(text);
    if (!root.IsMap() || !root["surface"] || !root["surface"].IsMap()) return false;
    const YAML::Node f = root["surface"]["file"];
    return f && (!f.IsScalar() || f.Scalar().find('/') != std::string::npos);
  } catch (const YAML::Exception&) {
    return false;  // parse_model reports it
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(tpsc::fuzz::as_text(data, size));
  if (names_foreign_file(text)) return -1;  // not added to the corpus
  try {
    const tpsc::model::Model m = tpsc::model::parse_model(text, "fuzz.yaml", base_dir());
    TPSC_FUZZ_REQUIRE(m.appearance.size() == m.object.primitives.size());
  } catch (const tpsc::model::ModelError& e) {
    const std::string what = e.what();
    TPSC_FUZZ_REQUIRE_ONE_LINE(what);
  }
  return 0;
}
