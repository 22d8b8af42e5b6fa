# cmake -DINPUT=FILE -DOUTPUT=FILE.cc -DNAME=function -P embed_text.cmake
# Writes a C++ source defining `const char* NAME()` that returns the text of INPUT, so a
# program carries a file's text without compiling it (calibrate's built-in table).
file(READ "${INPUT}" text)
set(delimiter "traction_embed")
string(FIND "${text}" ")${delimiter}\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains the raw-string delimiter )${delimiter}\"")
endif()
file(WRITE "${OUTPUT}.tmp"
  "// Written by cmake/embed_text.cmake from ${INPUT}: do not edit.\n"
  "namespace traction::cli {\n"
  "const char* ${NAME}() {\n"
  "  return R\"${delimiter}(${text})${delimiter}\";\n"
  "}\n"
  "}  // namespace traction::cli\n")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
