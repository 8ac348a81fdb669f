// Quantiles for consistency bands (NEES, NIS).
#pragma once


namespace fieldsense::filter {
/// Quantile of the standard normal distribution (Acklam's rational
/// approximation refined by one Halley step: |error| < 1e-12).
double normal_quantile(double p);
/// Quantile of the χ² distribution with `dof` degrees of freedom
/// (Wilson–Hilferty; relative error < 1e-3 for dof ≥ 30): the NEES band.
double chi_squared_quantile(int dof, double p);

}  // namespace fieldsense::filter
