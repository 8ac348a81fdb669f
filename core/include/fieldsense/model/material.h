// The material and boundary data both heat models share.
#pragma once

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
  void validate() const;          ///< "model.material.<key> = v: must be ..."
};

}  // namespace fieldsense::model
