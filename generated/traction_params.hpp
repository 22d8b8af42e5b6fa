// PROVISIONAL hand-written placeholder: replaced by `calibrate --curves data/soils.csv`.
#ifndef TRACTION_GENERATED_TRACTION_PARAMS_HPP
#define TRACTION_GENERATED_TRACTION_PARAMS_HPP
namespace traction::generated {
inline constexpr int kSchemaVersion = 1;
inline constexpr char kInputSha256[] = "0000000000000000000000000000000000000000000000000000000000000000";
inline constexpr char kModel[] = "two_exponential";
inline constexpr char kMethod[] = "paper";
inline constexpr int kCurveCount = 25;
inline constexpr double kSlipMax = 0.5;
inline constexpr double kKappa50First = 0.335;
inline constexpr double kKappa50Last = 0.83;
inline constexpr double kSubparameters[5][3] = {
    {0.38, 0.02, 0.0},  // a0
    {0.38, 0.02, 0.0},  // c0
    {7.0, 0.05, 0.0},   // b0
    {0.0, 0.0, 0.0},    // c1
    {0.0, 0.0, 0.0},    // b1
};
}  // namespace traction::generated
#endif
