# The figures a command wrote, checked for content rather than existence: each PNG
# starts with the PNG signature and is larger than an empty plot, each CSV has its
# header and the rows the command computes, and each gnuplot file holds its inline data
# blocks and the elements the figure must show. FIGURES is the directory of either
# `calibrate setpoint-plots` (5 soils x 101 sigmas; the maps' 2 strategies x 32361 grid
# points; 10 curves of 101 sigmas) or `calibrate --curves data/soils.csv --plots`
# (7 curves of 50 points, 25 family curves).
# Usage: cmake -DFIGURES=dir -P check_figures.cmake
function(fail what)
  message(FATAL_ERROR "${what}")
endfunction()

function(check_png name)
  set(f ${FIGURES}/${name})
  if(NOT EXISTS ${f})
    fail("${f}: missing")
  endif()
  file(READ ${f} head LIMIT 8 HEX)
  if(NOT head STREQUAL "89504e470d0a1a0a")
    fail("${f}: not a PNG (starts with ${head})")
  endif()
  file(SIZE ${f} size)
  if(size LESS 20000)  # these figures are 100-140 kB; an empty frame is a few kB
    fail("${f}: only ${size} bytes: no curves drawn")
  endif()
endfunction()

function(check_csv name header rows)
  set(f ${FIGURES}/${name})
  file(STRINGS ${f} lines)
  list(LENGTH lines n)
  # Line 1 says what made the file (calib::provenance_comment), line 2 that slips are
  # fractions (the figures show percent), line 3 is the header.
  list(GET lines 0 made_by)
  if(NOT made_by MATCHES "^# made by traction ")
    fail("${f}: first line '${made_by}' does not say what made it")
  endif()
  list(GET lines 1 units)
  if(NOT units MATCHES "^# .*as fractions")
    fail("${f}: second line '${units}' does not say that the values are fractions")
  endif()
  list(GET lines 2 first)
  if(NOT first STREQUAL header)
    fail("${f}: header '${first}', expected '${header}'")
  endif()
  math(EXPR data "${n} - 3")
  if(NOT data EQUAL rows)
    fail("${f}: ${data} data rows, expected ${rows}")
  endif()
endfunction()

# Rows of each inline data block ($dN << EOD ... EOD) of a gnuplot file, as a list.
function(gp_block_rows name out)
  file(STRINGS ${FIGURES}/${name} lines)
  set(counts)
  set(inside FALSE)
  foreach(line IN LISTS lines)
    if(line MATCHES "<< EOD$")
      set(inside TRUE)
      set(n 0)
    elseif(inside AND line STREQUAL "EOD")
      list(APPEND counts ${n})
      set(inside FALSE)
    elseif(inside)
      math(EXPR n "${n} + 1")
    endif()
  endforeach()
  set(${out} "${counts}" PARENT_SCOPE)
endfunction()

# How often a regex occurs in a gnuplot file.
function(gp_count name regex out)
  file(READ ${FIGURES}/${name} text)
  string(REGEX MATCHALL "${regex}" found "${text}")
  list(LENGTH found n)
  set(${out} ${n} PARENT_SCOPE)
endfunction()

function(expect_count name regex expected what)
  gp_count(${name} "${regex}" n)
  if(NOT n EQUAL expected)
    fail("${name}: ${n} ${what}, expected ${expected}")
  endif()
endfunction()

if(EXISTS ${FIGURES}/fits.png)
  foreach(png fits.png family.png parameters.png)
    check_png(${png})
  endforeach()
  check_csv(fits.csv "curve,slip,kappa_prime,fitted,residual,ci95_lo,ci95_hi,pi95_lo,pi95_hi" 350)
  check_csv(family.csv "k,kappa_at_s1,a0,c0,b0,c1,b1,d" 25)
  # fits: each fit in the legend with its NRMSE, one palette colour per curve (points,
  # line, residuals, confidence and prediction bands), model and method in the title,
  # slip in percent, residuals as points.
  expect_count(fits.gp "\\(NRMSE [0-9.]+ %\\)" 7 "fits with their NRMSE in the legend")
  expect_count(fits.gp "lc palette cb [1-7] " 35 "series coloured by the curve's palette colour")
  expect_count(fits.gp "with filledcurves" 14 "confidence and prediction bands")
  expect_count(fits.gp "with linespoints" 0 "residuals joined by lines")
  # The default, --model auto, keeps the linear model on these curves.
  expect_count(fits.gp "model two\\\\134_exponential\\\\134_linear, method joint" 1 "titles naming model and method")
  expect_count(fits.gp "set xlabel \"slip s \\[%\\]\"" 2 "slip axes in percent")
  # family: 25 curves coloured by k with a colour bar over [1, 25], the 7 reference curves
  # marked at their k.
  expect_count(family.gp "with lines lw 2 lc palette cb" 25 "family curves coloured by k")
  expect_count(family.gp "set cbrange \\[1:25\\]" 1 "colour ranges [1, n]")
  expect_count(family.gp "set cblabel \"" 1 "colour bars")
  expect_count(family.gp "\\(at k = [0-9.]+\\)" 7 "reference curves marked at their k")
  # parameters: six panels in a 2 x 3 grid, standard-error bars on the fitted ones, the
  # constant ones said in words: of the linear model that --model auto keeps on these
  # curves, a0, c0, b0, d fitted and c1, b1 = 0 on every curve.
  expect_count(parameters.gp "set multiplot layout 2,3" 1 "2 x 3 grids")
  expect_count(parameters.gp "with yerrorbars" 4 "panels with standard-error bars")
  expect_count(parameters.gp "on every curve" 2 "constant parameters said in words")
endif()

if(NOT EXISTS ${FIGURES}/setpoint_vs_sigma.png)
  return()
endif()
check_png(setpoint_vs_sigma.png)
check_png(setpoint_map.png)
check_csv(setpoint_vs_sigma.csv "k,rho_e,rho_i,sigma,status,setpoint,s0,kappa,eta_t" 505)
check_csv(setpoint_map.csv "sigma,slip,kappa,upd_con,status,index,setpoint" 64722)
gp_block_rows(setpoint_vs_sigma.gp blocks)
if(NOT blocks STREQUAL "101;101;101;101;101;101;101;101;101;101")
  fail("setpoint_vs_sigma.gp: data blocks of ${blocks} rows, expected 10 of 101")
endif()
# The maps are images on a continuous colour scale: one block of the whole grid per
# strategy (201 slips x 161 kappas; NaN where UPD_CON = 0), a colour bar titled.
gp_block_rows(setpoint_map.gp blocks)
list(GET blocks 0 first_map)
if(NOT first_map EQUAL 32361)
  fail("setpoint_map.gp: first data block of ${first_map} rows, expected the 32361 cells of a map")
endif()
file(STRINGS ${FIGURES}/setpoint_map.gp image_plots REGEX "with image")
file(STRINGS ${FIGURES}/setpoint_map.gp colour_bars REGEX "^set cblabel")
list(LENGTH image_plots n_images)
list(LENGTH colour_bars n_bars)
if(NOT n_images EQUAL 2 OR NOT n_bars EQUAL 2)
  fail("setpoint_map.gp: ${n_images} image plots and ${n_bars} colour bars, expected 2 of each")
endif()
