#include "traction/calib/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <random>
#include <stdexcept>
#include <system_error>

#include "traction/calib/errors.hpp"

namespace traction::calib {

namespace fs = std::filesystem;

namespace {

thread_local OutputSet* g_current = nullptr;
thread_local std::string g_group;

constexpr const char* kTempMarker = ".traction-tmp.";

[[noreturn]] void fail(const fs::path& p, const std::string& problem) {
  throw std::runtime_error(p.string() + ": " + problem);
}

std::string errno_text() { return std::strerror(errno); }

fs::path directory_of(const fs::path& p) { return p.has_parent_path() ? p.parent_path() : fs::path("."); }

// Follows symlinks in the last component only (a link's target may itself be a link);
// the directories on the way are used as they are.
fs::path follow_links(const fs::path& target) {
  fs::path p = target;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat st{};
    if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::error_code ec;
    const fs::path to = fs::read_symlink(p, ec);
    if (ec) fail(target, "cannot read the symbolic link: " + ec.message());
    p = to.is_absolute() ? to : directory_of(p) / to;
  }
  fail(target, "too many levels of symbolic links");
}

// The temporary files of one target share this prefix; the pid follows it.
std::string temp_prefix(const fs::path& effective) {
  std::string name = effective.filename().string();
  if (name.size() > 200) name.resize(200);  // room for the suffix within NAME_MAX
  return "." + name + kTempMarker;
}

// Removes the temporary files of `effective` left by runs that no longer exist. A live
// run's files (another process writing the same directory) are left alone.
void remove_stale_temps(const fs::path& effective) {
  const std::string prefix = temp_prefix(effective);
  std::error_code ec;
  for (fs::directory_iterator it(directory_of(effective), ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid <= 0 || pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    ::unlink(it->path().c_str());  // unlink never follows a link
  }
}

void write_all(int fd, std::string_view content, const fs::path& target) {
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(target, "write failed: " + errno_text());
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

}  // namespace

InputStream::InputStream(const std::string& path, std::uint64_t limit) : path_(path), limit_(limit) {
  // O_NONBLOCK: opening a FIFO without a writer returns at once instead of waiting.
  fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd_ < 0) throw InputError(path, 0, "cannot open the file: " + errno_text());
  struct stat st{};
  const auto refuse = [&](const std::string& problem) {
    ::close(fd_);
    throw InputError(path, 0, problem);
  };
  if (::fstat(fd_, &st) != 0) refuse("cannot stat the file: " + errno_text());
  if (S_ISDIR(st.st_mode)) refuse("is a directory, not a file");
  if (!S_ISREG(st.st_mode)) {
    refuse("is not a regular file (a FIFO, device or socket): inputs are read from regular files");
  }
  size_ = static_cast<std::uint64_t>(st.st_size);
  if (size_ > limit_) refuse(fmt::format("is larger than the input limit of {} MiB", limit_ >> 20));
}

InputStream::~InputStream() { ::close(fd_); }

std::size_t InputStream::read(char* buffer, std::size_t size) {
  for (;;) {
    const ssize_t n = ::read(fd_, buffer, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path_, 0, "read failed: " + errno_text());
    }
    used_ += static_cast<std::uint64_t>(n);
    if (used_ > limit_) {  // the file grew while read
      throw InputError(path_, 0, fmt::format("is larger than the input limit of {} MiB", limit_ >> 20));
    }
    return static_cast<std::size_t>(n);
  }
}

std::string read_input_file(const std::string& path, std::size_t limit) {
  InputStream in(path, limit);
  std::string text;
  text.resize(static_cast<std::size_t>(in.size_at_open()) + 1);
  std::size_t used = 0;
  for (;;) {
    if (used == text.size()) text.resize(std::min(limit + 1, 2 * text.size() + 4096));
    const std::size_t n = in.read(text.data() + used, text.size() - used);
    if (n == 0) break;
    used += n;
  }
  text.resize(used);
  return text;
}

OutputSet::~OutputSet() { rollback(); }

void OutputSet::rollback() noexcept {
  for (const Staged& s : staged_) {
    if (!s.done && !s.temp.empty()) ::unlink(s.temp.c_str());
  }
  // Only the directories this run created, and only if nothing was committed there.
  for (auto it = created_dirs_.rbegin(); it != created_dirs_.rend(); ++it) ::rmdir(it->c_str());
  staged_.clear();
  created_dirs_.clear();
}

void OutputSet::add_input(const fs::path& input) {
  struct stat st{};
  if (::stat(input.c_str(), &st) == 0) inputs_.push_back({st.st_dev, st.st_ino});
}

void OutputSet::make_directory(const fs::path& dir) {
  std::vector<fs::path> missing;
  for (fs::path p = dir; !p.empty(); p = p.parent_path()) {
    struct stat st{};
    if (::stat(p.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode)) fail(p, "exists and is not a directory");
      break;
    }
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    if (::mkdir(it->c_str(), 0777) != 0 && errno != EEXIST) fail(*it, "cannot create the directory: " + errno_text());
    created_dirs_.push_back(*it);
  }
}

void OutputSet::check(const fs::path& target) const { (void)checked(target); }

fs::path OutputSet::checked(const fs::path& target) const {
  if (target.empty() || !target.has_filename()) fail(target, "an output needs a file name");
  const fs::path effective = follow_links(target);
  struct stat st{};
  if (::stat(effective.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) fail(target, "is a directory: give a file name");
    if (S_ISFIFO(st.st_mode) || S_ISSOCK(st.st_mode)) {
      fail(target, "is a FIFO or socket: outputs are written to regular files or devices");
    }
    for (const Identity& in : inputs_) {
      if (in.dev == st.st_dev && in.ino == st.st_ino) {
        fail(target, "is also an input of this run: choose another output, the input is kept");
      }
    }
    if (S_ISREG(st.st_mode) && ((st.st_mode & 0222) == 0 || ::access(effective.c_str(), W_OK) != 0)) {
      fail(target, "is read-only: it is not replaced (make it writable or choose another output)");
    }
  } else if (errno != ENOENT) {
    fail(target, "cannot stat: " + errno_text());
  }
  const bool device = ::stat(effective.c_str(), &st) == 0 && (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode));
  if (!device) {
    const fs::path dir = directory_of(effective);
    struct stat ds{};
    if (::stat(dir.c_str(), &ds) != 0 || !S_ISDIR(ds.st_mode)) {
      fail(target, "directory " + dir.string() + " does not exist");
    }
    if (::access(dir.c_str(), W_OK | X_OK) != 0) fail(target, "directory " + dir.string() + " is not writable");
  }
  std::error_code ec;
  const fs::path canon = fs::weakly_canonical(effective, ec);
  for (const Staged& s : staged_) {
    std::error_code ec2;
    if (!ec && fs::weakly_canonical(s.effective, ec2) == canon && !ec2) {
      fail(target, "is given twice as an output of this run (also as " + s.target.string() + ")");
    }
  }
  return effective;
}

void OutputSet::stage(const fs::path& target, std::string_view content, const std::string& group) {
  Staged s;
  s.target = target;
  s.effective = checked(target);
  s.group = group;
  struct stat st{};
  const bool exists = ::stat(s.effective.c_str(), &st) == 0;
  if (exists && (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode))) {
    s.device_content = std::string(content);
    staged_.push_back(std::move(s));
    return;
  }
  remove_stale_temps(s.effective);
  const fs::path dir = directory_of(s.effective);
  const std::string prefix = temp_prefix(s.effective) + std::to_string(::getpid()) + ".";
  std::random_device rd;
  std::mt19937_64 rng((static_cast<std::uint64_t>(rd()) << 32) ^ rd());
  static const char kChars[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    std::string suffix;
    for (int i = 0; i < 8; ++i) suffix += kChars[rng() % (sizeof kChars - 1)];
    s.temp = dir / (prefix + suffix);
    // O_EXCL: never an existing file, never through a link planted under this name.
    fd = ::open(s.temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) fail(target, "cannot create a temporary file in " + dir.string() + ": " + errno_text());
  }
  if (fd < 0) fail(target, "cannot create a unique temporary file in " + dir.string());
  staged_.push_back(s);  // from here on the destructor removes the temporary file
  try {
    write_all(fd, content, target);
    // A replaced file keeps its permissions; a new one gets 0666 less the umask.
    if (exists && ::fchmod(fd, st.st_mode & 07777) != 0) fail(target, "chmod failed: " + errno_text());
    if (::fsync(fd) != 0) fail(target, "fsync failed: " + errno_text());
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) fail(target, "close failed: " + errno_text());
}

void OutputSet::commit() {
  std::vector<std::string> all;
  for (const Staged& s : staged_) all.push_back(s.group);
  commit(all);
}

void OutputSet::commit(const std::vector<std::string>& groups) {
  std::vector<std::string> replaced;
  for (Staged& s : staged_) {
    if (std::find(groups.begin(), groups.end(), s.group) == groups.end()) continue;
    const auto failed = [&](const std::string& why) {
      std::string also;
      for (const std::string& r : replaced) also += (also.empty() ? "; already written: " : ", ") + r;
      fail(s.target, why + also);
    };
    if (s.temp.empty()) {
      const int fd = ::open(s.effective.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
      if (fd < 0) failed("cannot open the device: " + errno_text());
      try {
        write_all(fd, s.device_content, s.target);
      } catch (const std::exception& e) {
        ::close(fd);
        failed(e.what());
      }
      ::close(fd);
    } else if (::rename(s.temp.c_str(), s.effective.c_str()) != 0) {
      failed("rename failed: " + errno_text());
    }
    s.done = true;
    replaced.push_back(s.target.string());
  }
  rollback();  // the outputs of the other groups
}

std::vector<fs::path> OutputSet::targets() const {
  std::vector<fs::path> out;
  for (const Staged& s : staged_) out.push_back(s.target);
  return out;
}

OutputSet::Scope::Scope(OutputSet& set, std::string group)
    : previous_(g_current), previous_group_(std::move(g_group)) {
  g_current = &set;
  g_group = std::move(group);
}

OutputSet::Scope::~Scope() {
  g_current = previous_;
  g_group = std::move(previous_group_);
}

void write_file_atomically(const fs::path& target, std::string_view content) {
  if (g_current != nullptr) {
    g_current->stage(target, content, g_group);
    return;
  }
  OutputSet one;
  one.stage(target, content);
  one.commit();
}

}  // namespace traction::calib
