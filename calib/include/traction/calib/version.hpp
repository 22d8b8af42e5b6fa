#pragma once
// What made an output: the tool's version and the source's `git describe`, compiled in
// (cmake/write_version.cmake), and the command line of this run, so that every report,
// summary and generated header can say how to make it again.
//
// The generated header records the version and the command but not the commit: the
// committed table must regenerate byte for byte from any commit of one release.
// Reports and summaries record the commit as well.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace traction::calib {

const char* version() noexcept;       // the project's version, e.g. "0.1.0"
const char* git_describe() noexcept;  // e.g. "v0.1.0-12-gabc1234-dirty", or "unknown"

// The command line of this run, set once by the executable's main(); argv[0] is kept
// as its file name only ("calibrate"), so that the line reads the same from any
// directory. Each argument that a POSIX shell would split or expand is single-quoted.
void set_command_line(int argc, const char* const* argv);
std::string command_line();
// The command line without the options that do not change a generated header (--report,
// --plots, -q): the header's "regenerate with" line, so that a run that also writes a
// report makes the same header as the main job.
std::string regeneration_command();

// "# made by traction VERSION (GIT_DESCRIBE) with: COMMAND\n": the first line of every
// CSV the tools write (their readers, and pandas with comment='#', skip it).
std::string provenance_comment();

// {"tool": "traction", "version", "git_describe", "command", "inputs": {path: sha256}}
// for the report of a run that read `inputs`.
nlohmann::json provenance_json(const std::vector<std::string>& inputs);

}  // namespace traction::calib
