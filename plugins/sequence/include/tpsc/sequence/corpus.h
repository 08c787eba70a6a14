// The robustness corpus: a spec (YAML) of real sequences built from the shared mOSD scenes by
// build_sequence, plus entries of the built-in synthetic scene, each tagged with its split
// ("tune": defaults may be chosen on it; "holdout": only reported), speed class and variant.
// Each built real sequence carries events.yaml (what happens when: jumps, lift-off, occlusion,
// dropped frames, holds) and its ground truth's per-frame speed, read back by read_events.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tpsc/sequence/builder.h"

namespace tpsc::seq {

struct CorpusEntry {
  std::string name;   // unique, e.g. "test0_l20_hand_jump"
  std::string kind;   // "real" (built by build_sequence) or "synthetic" (the built-in scene)
  std::string split;  // "tune" or "holdout"
  std::string scene;  // "test0".."test43" or "synthetic"
  std::uint32_t label = 0;
  std::string speed;    // "slow" | "hand" | "fast"
  std::string variant;  // "plain" | "liftoff" | "jump" | "occlusion" (| "drops" ...)
  BuildOptions build;   // kind real: everything build_sequence needs (scene path resolved)
  std::string object;   // kind synthetic: the built-in object (box, juice, milk, kinectbox)
  double synthetic_speed = 1.0;  // kind synthetic: `source.speed` of tpsc.source.synthetic
};

struct CorpusSpec {
  std::string name;
  std::vector<CorpusEntry> entries;
};

// Reads a corpus YAML (one-line errors naming file, line and key); data_dir resolves scene names
// ("test0" -> <data_dir>/mosd/test0.pcd).
bool load_corpus_spec(const std::string& path, const std::string& data_dir, CorpusSpec& out,
                      std::string& error);

// Builds one real entry into dir (frames/, groundtruth.txt, cameras.yaml, model.yaml,
// events.yaml, and last entry.txt: its fingerprint). e.build.out_dir is ignored: dir is used.
bool build_corpus_entry(const CorpusEntry& e, const std::string& dir, std::string& error);

// Everything an entry's frames depend on (scene path, label, every build option, the builder's
// version), as text; and whether dir holds a complete build of exactly that (its entry.txt).
std::string corpus_entry_fingerprint(const CorpusEntry& e);
bool corpus_entry_built(const CorpusEntry& e, const std::string& dir);

// SequenceEvents (what events.yaml holds) is declared in builder.h.

// Reads <dir>/events.yaml (written by build_sequence for every real sequence).
bool read_events(const std::string& dir, SequenceEvents& out, std::string& error);

}  // namespace tpsc::seq
