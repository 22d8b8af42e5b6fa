# data/soils.csv must be exactly what `calibrate reference` prints for the shipped B_n.
execute_process(COMMAND "${EXE}" reference --bn 7,10,15,20,30,45,80 --points 50
                RESULT_VARIABLE rc OUTPUT_VARIABLE printed)
file(READ "${SOURCE}/data/soils.csv" shipped)
if(NOT rc EQUAL 0 OR NOT printed STREQUAL shipped)
  message(FATAL_ERROR "data/soils.csv differs from `calibrate reference --bn 7,10,15,20,30,45,80`; "
                      "regenerate with: ./build/cli/calibrate reference --bn 7,10,15,20,30,45,80 > data/soils.csv")
endif()
