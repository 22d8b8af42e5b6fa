# The fitting controls of the main job through the real executable:
# --model auto on Brixius and Wismer-Luth curves, the weight column's errors, and the
# usage errors of --fix, --bounds, --starts.
set(fc_soils ${PROJECT_SOURCE_DIR}/data/soils.csv)
# Brixius's curves are one exponential minus a straight line: the linear model, and why.
usage_ok(model_auto_picks_linear_on_brixius "fit;--curves;${fc_soils};--model;auto;--out;@WORK@/auto.hpp;--report;@WORK@/auto.json"
         "-DEXPECT_STDOUT=chosen: two_exponential_linear: AICc [-0-9.]+ against [-0-9.]+: two_exponential_linear is lower by [0-9.]+, decisive")
# The header records the chosen model and why, and its "regenerate with" line is the auto
# command; auto is the default, so without --model the same.
usage_ok(model_auto_header_records_the_choice "fit;--curves;${fc_soils};--model;auto;--out;@WORK@/auto.hpp;-q"
         "-DEXPECT_FILE_REGEX=auto.hpp;regenerate with: calibrate --curves soils.csv --method joint --model auto\n// model: two_exponential_linear, chosen by --model auto: AICc -6022\\.68 against -4061\\.81 for two_exponential, delta AICc 1960\\.87 .*kModel\\[\\] = \"two_exponential_linear\"")
usage_ok(model_auto_is_the_default "fit;--curves;${fc_soils};--out;@WORK@/default.hpp;-q"
         "-DEXPECT_FILE_REGEX=default.hpp;regenerate with: calibrate --curves soils.csv --method joint --model auto\n// model: two_exponential_linear, chosen by --model auto: .*kModel\\[\\] = \"two_exponential_linear\"")
# An explicit model is recorded as asked.
usage_ok(model_as_asked_in_the_header "fit;--curves;${fc_soils};--model;two_exponential;--out;@WORK@/paper.hpp;-q"
         "-DEXPECT_FILE_REGEX=paper.hpp;--model two_exponential\n// model: two_exponential, as asked \\(--model two_exponential\\)\n.*kModel\\[\\] = \"two_exponential\"")
# Under the default, --fix d holds the linear model's d (the paper's model has none).
usage_ok(fix_d_under_the_default "fit;--curves;${fc_soils};--fix;d=0.05;--out;@WORK@/d.hpp;-q"
         "-DEXPECT_FILE_REGEX=d.hpp;--model auto --fix d=0.05\n.*{0.05, 0.0, 0.0},  // d\n")
usage_ok(model_auto_report_section "fit;--curves;${fc_soils};--model;auto;--out;@WORK@/auto.hpp;--report;@WORK@/auto.json;-q"
         "-DEXPECT_FILE_REGEX=auto.json;\"model_selection\": {.*\"aicc\".*\"bic\".*\"durbin_watson\".*\"chosen\": \"two_exponential_linear\"")
# Wismer-Luth curves are one exponential: the paper's model.
usage_ok(model_auto_keeps_the_papers_model_on_wismer_luth
         "fit;--curves;${CMAKE_CURRENT_SOURCE_DIR}/data/curves/wismer_luth.csv;--model;auto;--out;@WORK@/wl.hpp"
         "-DEXPECT_STDOUT=chosen: two_exponential: AICc")
# The report records the controls, the default seed included.
usage_ok(fit_controls_in_the_report "fit;--curves;${fc_soils};--fix;c1=0,b1=0;--bounds;b0=0:100;--starts;2;--seed;7;--out;@WORK@/f.hpp;--report;@WORK@/f.json;-q"
         "-DEXPECT_FILE_REGEX=f.json;\"fit_controls\": {.*\"b0\": {[^}]*\"upper\": 100.0[^}]*}.*\"fixed\": {[^}]*\"b1\": 0.0,[^}]*\"c1\": 0.0.*\"random_starts\": 2,[^}]*\"seed\": 7")
cli_case(fit_controls.bad_weight 1 "^calibrate: error: .*bad_weight\\.csv:5: weight 0 is not positive"
         --curves ${CMAKE_CURRENT_SOURCE_DIR}/data/curves/bad_weight.csv --out @OUT@)
cli_case(fit_controls.fix_unknown_name 2 "^calibrate: error: --fix 'e1=0': expected NAME=\\.\\.\\. with NAME one of a0, c0, b0, c1, b1, d"
         --curves ${fc_soils} --fix e1=0 --out @OUT@)
cli_case(fit_controls.fix_not_a_number 2 "^calibrate: error: --fix 'c1=zero': 'zero' is not a finite number"
         --curves ${fc_soils} --fix c1=zero --out @OUT@)
cli_case(fit_controls.fix_beyond_bound 2 "^calibrate: error: --fix/--bounds: the fixed value of c0 must be finite and within its bounds"
         --curves ${fc_soils} --fix c0=6 --out @OUT@)
cli_case(fit_controls.fix_d_in_the_papers_model 2 "^calibrate: error: --fix: d is not a parameter of the model two_exponential"
         --curves ${fc_soils} --model two_exponential --fix d=0 --out @OUT@)
cli_case(fit_controls.bounds_bad_form 2 "^calibrate: error: --bounds 'b0=100': expected NAME=LOWER:UPPER"
         --curves ${fc_soils} --bounds b0=100 --out @OUT@)
cli_case(fit_controls.bounds_negative 2 "^calibrate: error: --fix/--bounds: the lower bound of c0 must be finite and >= 0"
         --curves ${fc_soils} --bounds c0=-1:3 --out @OUT@)
cli_case(fit_controls.bounds_infinite_rate 2 "^calibrate: error: --fix/--bounds: the upper bound of b0 must be finite"
         --curves ${fc_soils} --bounds b0=0:inf --out @OUT@)
cli_case(fit_controls.max_iterations_zero 2 "^calibrate: error: --max-iterations: Value 0 not in range"
         --curves ${fc_soils} --max-iterations 0 --out @OUT@)
# A box narrower than the local refinement's first step (BOBYQA needs two steps between
# the bounds) still calibrates, the fits it makes degenerate saying so.
cli_case(fit_controls.narrow_rate_box 0 "calibrate: warning: curve 'Bn=7' \\(line 4\\): the fit is degenerate"
         --curves ${fc_soils} --bounds b1=0.5:0.6 --out @OUT@ -q)
# A box that leaves the paper's model no valid family: the refusal names what the
# paper's family and the joint method's best attempt break, and does not offer the joint
# method it used.
cli_case(fit_controls.box_without_a_valid_family 1
         "calibrate: error: [^\n]*no family met every condition; the best one, paper[^\n]*the paper's regressions do not follow these curves; the joint method's best attempt, joint [^\n]*breaks Theorem 1"
         --curves ${fc_soils} --model two_exponential --bounds b0=9:10 --out @OUT@ -q)
