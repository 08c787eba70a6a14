// The process environment the host owns, set by the `tpsc` executable before any plugin or core
// library loads (apps/tpsc/main.cpp). Header only and without dependencies, so that the
// executable needs nothing of the framework to set it.
#pragma once

#include <cstdlib>

namespace tpsc::fw {

// OMP_WAIT_POLICY=passive unless the user set it. OpenMP (libgomp, which PCL and the plugin
// cores load) reads it once, when it loads. Under OpenMP's default policy a team's worker spins
// for a while after each parallel region and so takes its core from the pipeline's other threads
// (prefetched sources, the sequence source's read-ahead): the real sequence ran ~15 % slower end
// to end on 2 cores (docs/real-data.md).
inline void prepare_process_environment() { ::setenv("OMP_WAIT_POLICY", "passive", 0); }

}  // namespace tpsc::fw
