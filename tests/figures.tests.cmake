# Every command that writes figures, run once with --plot-format png,svg,pdf, and every
# image it wrote opened (check_images.cmake): complete in each format, the SVG with the
# number of plotted series the figure has, its legend in the file's order and the
# labels it must show, and no ASCII spelling of a symbol or second unit style.

set(figures_work ${CMAKE_CURRENT_BINARY_DIR}/figures)
set(all_formats "png;svg;pdf")
# Text in the SVGs that a figure spells otherwise: κ, κ′, η_t, ρ_e, σ as symbols, units
# in brackets.
set(ascii_symbols "kappa|eta_t|eta\\(|rho_e|rho_i|sigma|\\(%\\)|\\(-\\)|\\[m/s\\]\\(")

# figure_case(NAME EXIT FIGDIR "stem=series;..." "stem|regex;..." command...)
function(figure_case name expect_exit figdir figures texts)
  add_test(NAME figures.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DARGS=${ARGN};--plot-format;png,svg,pdf"
                   -DEXPECT_EXIT=${expect_exit} -DFIGDIR=${figdir} "-DFORMATS=${all_formats}"
                   "-DFIGURES=${figures}" "-DTEXTS=${texts}" "-DFORBIDDEN=${ascii_symbols}"
                   -DWORKDIR=${figures_work}/${name} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_images.cmake)
  set_tests_properties(figures.${name} PROPERTIES LABELS cli)
endfunction()

# fits: 7 curves x (prediction band, confidence band, points, line) + 7 residual series;
# family: 25 curves + 7 reference curves; parameters: 3 panels x 4 series (the constant
# ones said in words), of the paper's model. The fits over the data's whole slip range,
# subscripts drawn.
figure_case(calibrate 0 p "fits=35;family=32;parameters=12"
            "fits|Bn=7 .*Bn=10 .*Bn=15 .*Bn=20 .*Bn=30 .*Bn=45 .*Bn=80 .*Residuals;fits|95 % confidence band;fits|κ′;parameters|>a</tspan><tspan[^>]*dy=.[0-9.]+px.>0<;parameters|κ′\\(50 %\\)"
            --curves ${PROJECT_SOURCE_DIR}/data/soils.csv --model two_exponential --out @WORK@/h.hpp --plots @WORK@/p -q)
# A refused run: the fits of the file's curves in its order (fast, slow, mid; their
# levels order them slow, mid, fast), the crossing pair circled, both slips of the
# crossing marked; 3 x 4 + 3 + 1 series, no family.
figure_case(refused 1 p "fits=16"
            "fits|<title>fast [^<]*</title>.*<title>slow [^<]*</title>.*<title>mid [^<]*</title>;fits|refusal names .fast. and .mid.;fits|fault at s = 50.0 %;fits|fault at s = 5.0 %;fits|REFUSED"
            --curves ${CMAKE_CURRENT_SOURCE_DIR}/data/curves/crossing_family.csv --out @WORK@/h.hpp --plots @WORK@/p -q)
# field: band, data, fit + band, zero line, residuals; η_t with 5 set-points. The file's
# name in the title, not its path.
figure_case(field 0 p "field_fit=6;field_efficiency=6"
            "field_fit|>free fit of points[.]csv<;field_fit|ρ</tspan><tspan[^>]*>e<;field_efficiency|η</tspan><tspan[^>]*>t<"
            field --data ${CMAKE_CURRENT_SOURCE_DIR}/data/field/points.csv --plots @WORK@/p -q)
# set-point maps at sigma = 0.25 (nothing clipped, said in the title) and 1 (everything
# at s1, marked): image, two edge curves, the minimum slip, the clipped cells.
figure_case(setpoint_plots 0 p "setpoint_vs_sigma=10;setpoint_map=9"
            "setpoint_map|none clipped at s;setpoint_map|>set-point clipped at s</tspan>;setpoint_vs_sigma|σ"
            setpoint-plots --map-sigma 0.25,1 --plots @WORK@/p -q)
# The paper's simulated study: the soil changes named in closed_loop and estimates.
figure_case(simulate 0 out "traction_curves=12;setpoint_vs_sigma=9;closed_loop=9;estimates=4;estimated_curves=6"
            "closed_loop|>soil I<.*>soil II<.*>soil III<;estimates|>soil II<;traction_curves|η</tspan>"
            simulate --scenario paper --out-dir @WORK@/out -q)

# A format gnuplot is not asked for is a usage error naming the choices.
cli_case(usage.plot_format 2 "--plot-format: 'jpeg' is not an image format; choose from png, svg, pdf"
         --curves ${PROJECT_SOURCE_DIR}/data/soils.csv --out @OUT@ --plots @WORK@/p --plot-format png,jpeg)
