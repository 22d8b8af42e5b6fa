#include "traction/sim/traction_model.hpp"

#include <cmath>

#include "traction/calib/brixius.hpp"

namespace traction::sim {

namespace {

// Driving-side values at |s|, mirrored for braking: mu odd, rho_e even.
WheelTraction mirrored(WheelTraction w, double s) noexcept {
  if (s < 0.0) {
    w.mu = -w.mu;
    w.rho_e_slope = -w.rho_e_slope;
  }
  return w;
}

}  // namespace

const char* traction_model_name(TractionModel m) {
  switch (m) {
    case TractionModel::kAsabeD497: return "asabe_d497";
    case TractionModel::kWismerLuth: return "wismer_luth";
    case TractionModel::kJanosiHanamoto: return "janosi_hanamoto";
    case TractionModel::kFamily: break;
  }
  return "family";
}

double brixius_mobility(double cone_index, double width, double diameter, double section_height,
                        double deflection, double load) noexcept {
  if (!(cone_index > 0.0 && width > 0.0 && diameter > 0.0 && section_height > 0.0 && deflection >= 0.0 &&
        load > 0.0))
    return 0.0;
  return cone_index * width * diameter / load * (1.0 + 5.0 * deflection / section_height) /
         (1.0 + 3.0 * width / diameter);
}

double wismer_luth_numeric(double cone_index, double width, double diameter, double load) noexcept {
  if (!(cone_index > 0.0 && width > 0.0 && diameter > 0.0 && load > 0.0)) return 0.0;
  return cone_index * width * diameter / load;
}

double wismer_luth_gross_traction(double cn, double s) noexcept { return 0.75 * (1.0 - std::exp(-0.3 * cn * s)); }

double wismer_luth_motion_resistance(double cn) noexcept { return 1.2 / cn + 0.04; }

WheelTraction brixius_wheel(double cone_index, double width, double diameter, double section_height,
                            double deflection, double load, double s) noexcept {
  const double bn = brixius_mobility(cone_index, width, diameter, section_height, deflection, load);
  if (!(bn > 0.0)) return {};
  const double a = std::fabs(s);
  const double gt = calib::brixius_gross_traction(bn, a);
  const double mr = gt - calib::brixius_net_traction(bn, a);
  WheelTraction w;
  w.rho_i = calib::kBrixiusRhoI;
  w.mu = gt - w.rho_i;
  w.mu_slope = 0.88 * (1.0 - std::exp(-0.1 * bn)) * 7.5 * std::exp(-7.5 * a);
  w.rho_e = mr - w.rho_i;
  w.rho_e_slope = 0.5 / std::sqrt(bn);
  return mirrored(w, s);
}

WheelTraction wismer_luth_wheel(double cone_index, double width, double diameter, double load, double s) noexcept {
  const double cn = wismer_luth_numeric(cone_index, width, diameter, load);
  if (!(cn > 0.0)) return {};
  const double a = std::fabs(s);
  WheelTraction w;
  w.rho_i = 0.0;
  w.mu = wismer_luth_gross_traction(cn, a);
  w.mu_slope = 0.75 * 0.3 * cn * std::exp(-0.3 * cn * a);
  w.rho_e = wismer_luth_motion_resistance(cn);
  w.rho_e_slope = 0.0;
  return mirrored(w, s);
}

double janosi_hanamoto_thrust(const TrackSoil& soil, double width, double length, double load, double s) noexcept {
  if (!(width > 0.0 && length > 0.0 && load > 0.0 && soil.shear_modulus > 0.0)) return 0.0;
  const double a = std::fabs(s);
  const double shear = width * length * soil.cohesion + load * std::tan(soil.friction_angle);
  const double u = a * length / soil.shear_modulus;
  // 1 - (1 - e^-u) / u, by its series where u is small (the difference cancels).
  const double developed = u < 1e-4 ? u / 2.0 - u * u / 6.0 : 1.0 - -std::expm1(-u) / u;
  return shear * developed;
}

double bekker_compaction_resistance(const TrackSoil& soil, double width, double length, double load) noexcept {
  if (!(width > 0.0 && length > 0.0 && load > 0.0 && soil.n > 0.0)) return 0.0;
  const double k = soil.k_c / width + soil.k_phi;
  if (!(k > 0.0)) return 0.0;
  const double z0 = std::pow(load / (width * length) / k, 1.0 / soil.n);
  return width * k * std::pow(z0, soil.n + 1.0) / (soil.n + 1.0);
}

WheelTraction janosi_hanamoto_track(const TrackSoil& soil, double width, double length, double load, double rho_i,
                                    double s) noexcept {
  if (!(width > 0.0 && length > 0.0 && load > 0.0 && soil.shear_modulus > 0.0)) return {};
  const double a = std::fabs(s);
  WheelTraction w;
  w.rho_i = rho_i;
  w.mu = janosi_hanamoto_thrust(soil, width, length, load, a) / load;
  // dF/ds = shear (1 - e^-u (1 + u)) / (u s) with u = s l / K; its limit at s = 0 is shear l / (2 K).
  const double shear = width * length * soil.cohesion + load * std::tan(soil.friction_angle);
  const double u = a * length / soil.shear_modulus;
  const double du = length / soil.shear_modulus;
  w.mu_slope = (u < 1e-4 ? du / 2.0 - u * du / 3.0 : -(std::expm1(-u) + u * std::exp(-u)) / (u * a)) * shear / load;
  w.rho_e = bekker_compaction_resistance(soil, width, length, load) / load;
  w.rho_e_slope = 0.0;
  return mirrored(w, s);
}

}  // namespace traction::sim
