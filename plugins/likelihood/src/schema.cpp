#include "tpsc/likelihood/schema.h"

namespace tpsc::lik {

std::vector<sdk::ParamSpec> likelihood_params(Variant v, const SchemaText& text) {
  using sdk::ParamSpec;
  std::vector<ParamSpec> p;
  p.push_back(ParamSpec::real("radius", 0.01, "search radius r [m]: nearest scene point within r")
                  .range(1e-4, 1.0));
  p.push_back(ParamSpec::real("beta", 0.5, "weight of the normal term (1 - n_m.n_I)/2 in e")
                  .range(0.0, 10.0));
  p.push_back(ParamSpec::real("sigma", 0.01, "log-likelihood = -D^2 / sigma").range(1e-9, 1e9));
  if (v != Variant::Point) {
    p.push_back(ParamSpec::integer("hue_bins", 8, "hue bins of the colour histogram").range(1, 64));
    p.push_back(
        ParamSpec::integer("sat_bins", 8, "saturation bins of the colour histogram").range(1, 64));
  }
  if (v == Variant::Fused)
    p.push_back(
        ParamSpec::real("alpha_c", 0.3, "colour weight: D_f = (1-a) D_p + a D_c").range(0.0, 1.0));
  p.push_back(ParamSpec::real("min_visible", 0.1,
                              "fraction of the model's points a pose must show; a shortfall counts "
                              "as unmatched points (0 = the paper's D)")
                  .range(0.0, 1.0));
  p.push_back(ParamSpec::integer("threads", 0, text.threads).range(0, 1024));
  p.push_back(
      ParamSpec::string("structure", "field", text.structure).one_of({"field", "dense", "hash"}));
  p.push_back(
      ParamSpec::real("field_cell", 0.0, "field cell size h [m] (structure field); 0 = radius / 2")
          .range(0.0, 1.0));
  return p;
}

}  // namespace tpsc::lik
