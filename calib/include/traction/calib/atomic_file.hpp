#pragma once
// Writes that never leave a partial file behind: the content goes to a temporary file
// in the target's directory, is flushed, and is renamed over the target only when
// complete. An existing output is replaced whole or not at all.
//
// Example:
//   traction::calib::write_file_atomically("generated/traction_params.hpp", text);

#include <filesystem>
#include <string_view>

namespace traction::calib {

// Throws std::runtime_error naming the path when the directory is missing or the write
// or rename fails; the target is then unchanged.
void write_file_atomically(const std::filesystem::path& target, std::string_view content);

}  // namespace traction::calib
