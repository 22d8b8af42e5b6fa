#pragma once
// A fixed set of threads for the independent pieces of a calibration: the starts of one
// curve's fit and the joint method's starts. run(count, body) calls body(i) once for each
// i in [0, count) and returns when all have returned; each body writes only its own
// slot i, and the caller combines the slots in index order, so the result is the same
// bits for any number of threads.
#include <cstddef>
#include <functional>
#include <memory>

namespace traction::fit {

class ThreadPool {
 public:
  // `threads` >= 1 run the bodies: the caller of run() and threads - 1 workers.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const noexcept;
  // Blocks until every body has run. A body's exception is rethrown here, that of the
  // lowest index when several throw. A run from inside a body (or while another thread's
  // run is under way) runs its bodies serially on the calling thread.
  void run(std::size_t count, const std::function<void(std::size_t)>& body);

  // The threads the machine runs at once (std::thread::hardware_concurrency), at least 1.
  static int hardware_threads() noexcept;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// body(i) for i in [0, count): on `pool`, or serially in index order without one.
void run_indexed(ThreadPool* pool, std::size_t count, const std::function<void(std::size_t)>& body);

}  // namespace traction::fit
