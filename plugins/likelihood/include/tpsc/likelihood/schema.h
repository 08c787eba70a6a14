#pragma once
// The parameters of the D_p / D_c / D_f likelihood models, one list for the CPU plugin
// (tpsc.likelihood.*) and the GPU plugin (tpsc.cuda.likelihood.*), so that switching a pipeline
// between them keeps every parameter. Only what `threads` and `structure` mean differs.
#include <string>
#include <vector>

#include "tpsc/likelihood/likelihood.h"
#include "tpsc/sdk/params.h"

namespace tpsc::lik {

struct SchemaText {
  std::string threads;    // description of `threads`
  std::string structure;  // description of `structure`
};

std::vector<sdk::ParamSpec> likelihood_params(Variant v, const SchemaText& text);

}  // namespace tpsc::lik
