#pragma once
// The plant's wheel-soil traction: which equations give each wheel's forces, chosen in
// the scenario ("plant": {"traction": ...}; docs/online.md, "Plant traction models").
//
// Every model is written in the plant's quantities (docs/method.md section 2): per wheel
// the horizontal soil force coefficient mu(s), the external (soil) rolling resistance
// rho_e(s) and the tyre's internal resistance rho_i, so that in steady state
//
//   M / (r_d F_z) = mu + rho_i      gross traction ratio GT (torque)
//   F_net / F_z   = mu - rho_e      net traction ratio NT (pull)
//   GT - NT       = rho_e + rho_i   motion resistance ratio MR.
//
// kFamily      the controller's own model: mu = kappa'(s; q) of the soil, rho_e and rho_i
//              constants (soil.hpp). The paper's tables are made with it.
// kAsabeD497   Brixius (1987), ASABE D497 (bias-ply tyres), with the wheel's dynamic load W:
//                B_n = (CI b d / W) (1 + 5 delta / h) / (1 + 3 b / d),
//                GT = 0.88 (1 - exp(-0.1 B_n)) (1 - exp(-7.5 s)) + 0.04,
//                MR = 1 / B_n + 0.04 + 0.5 s / sqrt(B_n),
//              read as rho_i = 0.04, mu = GT - 0.04, rho_e = 1 / B_n + 0.5 s / sqrt(B_n)
//              (calib/brixius.hpp holds the GT and NT equations). The deflection delta is
//              the tyre's under its load (Guskov, runtime/tyre.hpp), so both B_n and the
//              rolling radius follow the load and the inflation pressure.
// kWismerLuth  Wismer and Luth (1973), with the wheel numeric C_n = CI b d / W:
//                GT = 0.75 (1 - exp(-0.3 C_n s)),   MR = 1.2 / C_n + 0.04,
//              read as rho_i = 0 (the torque ratio has no constant), mu = GT,
//              rho_e = MR.
//
// kJanosiHanamoto  a track (one per drive; plant.hpp TrackSpec): the shear stress of
//              Janosi and Hanamoto (1961), tau(j) = (c + p tan phi)(1 - exp(-j / K)) at shear
//              displacement j = s x, x from the front of a contact of length l and width b
//              under uniform pressure p = W / (b l), integrated over the contact (Wong 2001,
//              Theory of Ground Vehicles, ch. 2):
//                F = (b l c + W tan phi) (1 - K / (s l) (1 - exp(-s l / K))),
//              and Bekker's compaction resistance under that pressure, with sinkage
//              z0 = (p / (k_c / b + k_phi))^(1/n):
//                R_c = b (k_c / b + k_phi) z0^(n+1) / (n + 1),
//              read as mu = F / W, rho_e = R_c / W, rho_i the configured tyre.rho_i (the
//              track's internal resistance). The soil's parameters are Bekker's (TrackSoil),
//              not the cone index.
//
// Units: CI in Pa, b (section width), d (overall diameter 2 r_0), h (section height),
// delta in m, W in N. Braking (s < 0) mirrors driving: mu odd, rho_e even in s.
//
// Example:
//   traction::sim::WheelTraction w = traction::sim::brixius_wheel(1.2e6, 0.6, 1.6, 0.45, 0.06, 16e3, 0.12);
//   double torque_ratio = w.mu + w.rho_i;     // GT at 12 % slip

namespace traction::sim {

enum class TractionModel { kFamily, kAsabeD497, kWismerLuth, kJanosiHanamoto };
const char* traction_model_name(TractionModel m);

struct WheelTraction {
  double mu = 0.0;
  double mu_slope = 0.0;     // d mu / d s
  double rho_e = 0.0;
  double rho_e_slope = 0.0;  // d rho_e / d s
  double rho_i = 0.0;
  double net() const noexcept { return mu - rho_e; }
};

// Bekker's and Janosi-Hanamoto's soil parameters, SI: c Pa, phi rad, K m, k_c N/m^(n+1),
// k_phi N/m^(n+2). The defaults are illustrative values of a firm sandy loam, of the order
// Wong (2001, Table 2.3) lists; measure them (bevameter, shear ring) for a real field.
struct TrackSoil {
  double cohesion = 4.8e3;
  double friction_angle = 0.3490658503988659;  // 20 degrees
  double shear_modulus = 0.025;   // K
  double k_c = 52.5e3;
  double k_phi = 1128e3;
  double n = 0.9;
};

// Thrust F (N) and compaction resistance R_c (N) of a track of contact length l and width b
// under load W (the equations above); 0 when an input is not positive.
double janosi_hanamoto_thrust(const TrackSoil& soil, double width, double length, double load, double s) noexcept;
double bekker_compaction_resistance(const TrackSoil& soil, double width, double length, double load) noexcept;
WheelTraction janosi_hanamoto_track(const TrackSoil& soil, double width, double length, double load, double rho_i,
                                    double s) noexcept;

// B_n of ASABE D497 and C_n of Wismer-Luth; 0 when an input is not positive.
double brixius_mobility(double cone_index, double width, double diameter, double section_height,
                        double deflection, double load) noexcept;
double wismer_luth_numeric(double cone_index, double width, double diameter, double load) noexcept;

// Wismer-Luth's ratios as functions of C_n and slip (s >= 0).
double wismer_luth_gross_traction(double cn, double s) noexcept;
double wismer_luth_motion_resistance(double cn) noexcept;

// One wheel at slip s on a soil of cone index CI. All zero when the mobility number is 0.
WheelTraction brixius_wheel(double cone_index, double width, double diameter, double section_height,
                            double deflection, double load, double s) noexcept;
WheelTraction wismer_luth_wheel(double cone_index, double width, double diameter, double load, double s) noexcept;

}  // namespace traction::sim
