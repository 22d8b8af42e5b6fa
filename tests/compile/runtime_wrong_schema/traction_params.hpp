// A generated header from a future generator (schema 4): the runtime must refuse it at
// compile time (CTest runtime.compile_fail.schema_version).
#ifndef TRACTION_GENERATED_TRACTION_PARAMS_HPP
#define TRACTION_GENERATED_TRACTION_PARAMS_HPP
namespace traction::generated {
inline constexpr int kSchemaVersion = 4;
inline constexpr int kCurveCount = 25;
inline constexpr double kSlipMax = 0.5;
inline constexpr double kSubparameters[6][3] = {
    {0.3, 0.04, 0.0}, {0.3, 0.04, 0.0}, {10.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
}  // namespace traction::generated
#endif
