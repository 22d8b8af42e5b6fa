#include "traction/calib/atomic_file.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

namespace traction::calib {

void write_file_atomically(const std::filesystem::path& target, std::string_view content) {
  namespace fs = std::filesystem;
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw std::runtime_error(target.string() + ": directory " + dir.string() + " does not exist");
  }
  // mkstemp gives a unique name in the same directory, so rename() stays atomic.
  std::string tmpl = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) {
    throw std::runtime_error(target.string() + ": cannot create a temporary file: " +
                             std::strerror(errno));
  }
  const auto fail = [&](const char* what) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    std::remove(tmpl.c_str());
    throw std::runtime_error(target.string() + ": " + what + ": " + reason);
  };
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) fail("fsync failed");
  if (::fchmod(fd, 0644) != 0) fail("chmod failed");
  if (::close(fd) != 0) {
    std::remove(tmpl.c_str());
    throw std::runtime_error(target.string() + ": close failed");
  }
  if (std::rename(tmpl.c_str(), target.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmpl.c_str());
    throw std::runtime_error(target.string() + ": rename failed: " + reason);
  }
}

}  // namespace traction::calib
