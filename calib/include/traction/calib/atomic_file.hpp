#pragma once
// The file layer of every command: inputs read with limits, and outputs written as one
// transaction.
//
// A run stages each output in a temporary file created exclusively (O_CREAT | O_EXCL |
// O_NOFOLLOW) beside its target, named ".NAME.traction-tmp.PID.XXXXXX", and renames the
// staged files into place only at commit(), after every check of the run has passed.
// Nothing a user owns is touched before that: a run that fails (or throws) removes its
// temporary files and the directories it created. Before an output is staged it is
// checked: not one of the run's inputs (same device and inode, through links), not
// given twice, not a directory, FIFO or socket, not read-only, its directory exists.
// A device (/dev/null, a terminal) is written to at commit, never replaced. A symlinked
// target is written through: the file the link points to is replaced and the link stays,
// as editors do. Temporary files left by a killed run (kill -9) carry the dead process's
// id and are removed by the next run that writes the same target.
//
// Example:
//   traction::calib::OutputSet out;
//   out.add_input("curves.csv");
//   out.stage("generated/traction_params.hpp", header);          // group "" (main output)
//   out.stage("report.json", report, "diagnostics");
//   out.commit();                 // or out.commit({"diagnostics"}): the header is dropped
//
// Code that writes through write_file_atomically() or calib::render() (plot.hpp) stages
// into the OutputSet made current by an OutputSet::Scope on this thread, so a writer need
// not know about the transaction it is part of.

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace traction::calib {

// The largest input any reader accepts, in bytes (curves, field data, vehicle, scenario,
// an existing output read for comparison). Larger files and anything that is not a
// regular file (FIFO, /dev/zero, a directory) are refused before a byte is read.
inline constexpr std::size_t kMaxInputBytes = std::size_t{256} << 20;

// Field data (points and sensor logs) are streamed, not held: memory grows with the
// points kept, not with the file, so their limit is far larger.
inline constexpr std::uint64_t kMaxStreamedInputBytes = std::uint64_t{16} << 30;

// A regular file opened for reading in pieces, with the checks of read_input_file: it
// must exist and be a regular file (a FIFO is refused without blocking), and reading
// more than `limit` bytes (a file larger than that, or one that grows while read)
// throws InputError naming the file.
class InputStream {
 public:
  InputStream(const std::string& path, std::uint64_t limit);
  InputStream(const InputStream&) = delete;
  InputStream& operator=(const InputStream&) = delete;
  ~InputStream();

  // Up to `size` bytes into `buffer`; 0 at the end of the file.
  std::size_t read(char* buffer, std::size_t size);
  std::uint64_t size_at_open() const noexcept { return size_; }
  const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
  std::uint64_t limit_;
  std::uint64_t size_ = 0;
  std::uint64_t used_ = 0;
  int fd_ = -1;
};

// Reads a whole regular file of at most `limit` bytes. Throws InputError naming the file
// when it is missing, not a regular file (never blocks on a FIFO) or larger than limit.
std::string read_input_file(const std::string& path, std::size_t limit = kMaxInputBytes);

class OutputSet {
 public:
  OutputSet() = default;
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  // Removes every temporary file not committed and the directories created (if empty).
  ~OutputSet();

  // Records an input of the run by identity; no output may then be the same file.
  // A missing input is ignored here (its reader reports it).
  void add_input(const std::filesystem::path& input);

  // Checks that `target` could be an output (see the header comment) without staging
  // it, so that a run refuses a bad output before it computes anything. Throws
  // std::runtime_error naming the path.
  void check(const std::filesystem::path& target) const;

  // Creates `dir` (and missing parents) for outputs; on rollback it is removed again if
  // still empty. Refuses an existing non-directory.
  void make_directory(const std::filesystem::path& dir);

  // Checks `target` and writes `content` to its temporary file (or, for a device,
  // keeps it for commit). `group` names a subset for commit(groups).
  void stage(const std::filesystem::path& target, std::string_view content, const std::string& group = "");

  // Renames every staged output into place (writes devices), in staging order.
  void commit();
  // Commits only the outputs of the named groups; the others are discarded.
  void commit(const std::vector<std::string>& groups);

  // The targets staged so far, as given.
  std::vector<std::filesystem::path> targets() const;

  // Makes `set` the current set of this thread for write_file_atomically and render,
  // staging under `group`; restores the previous one when destroyed.
  class Scope {
   public:
    explicit Scope(OutputSet& set, std::string group = "");
    ~Scope();
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    OutputSet* previous_;
    std::string previous_group_;
  };

 private:
  struct Identity {
    dev_t dev;
    ino_t ino;
  };
  struct Staged {
    std::filesystem::path target;     // as given
    std::filesystem::path effective;  // after following symlinks: what is replaced
    std::filesystem::path temp;       // empty for a device
    std::string device_content;       // devices only
    std::string group;
    bool done = false;
  };
  // The checks of check(); returns the effective path (links followed).
  std::filesystem::path checked(const std::filesystem::path& target) const;
  void rollback() noexcept;

  std::vector<Identity> inputs_;
  std::vector<Staged> staged_;
  std::vector<std::filesystem::path> created_dirs_;
};

// Writes one output: staged into the current OutputSet (see Scope) when there is one,
// else as a transaction of its own, committed at once. Throws std::runtime_error naming
// the path when a check fails or the write fails; the target is then unchanged.
void write_file_atomically(const std::filesystem::path& target, std::string_view content);

}  // namespace traction::calib
