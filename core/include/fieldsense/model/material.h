// The material and boundary data both heat models share.
#pragma once

#include "fieldsense/options.h"

namespace fieldsense::model {

/// Material and boundary data (steel, 316L-like defaults). SI units.
struct MaterialOptions {
  double density = 7900;          ///< ρ, kg/m³
  double specific_heat = 500;     ///< c_p, J/(kg·K)
  double conductivity = 20;       ///< k, W/(m·K)
  double emissivity = 0.7;        ///< ε, 0 switches radiation off
  double convection = 15;         ///< h, W/(m²·K)
  double ambient_temperature = 300;     ///< T_amb, K
  double deposition_temperature = 1700; ///< prior mean of a new point, K
  double substrate_temperature = 300;   ///< the substrate plate's initial temperature, K
  /// The config keys under model.material, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("density", o.density, 100.0, 30000.0);
    v.field("specific_heat", o.specific_heat, 50.0, 10000.0);
    v.field("conductivity", o.conductivity, 0.01, 1000.0);
    v.field("emissivity", o.emissivity, 0.0, 1.0);
    v.field("convection", o.convection, 0.0, 10000.0);
    v.field("ambient_temperature", o.ambient_temperature, 1.0, 2000.0);
    v.field("deposition_temperature", o.deposition_temperature, 1.0, 6000.0);
    v.field("substrate_temperature", o.substrate_temperature, 1.0, 6000.0);
  }
  void validate() const;  ///< "model.material.<key> = v: must be ..."
};

}  // namespace fieldsense::model
