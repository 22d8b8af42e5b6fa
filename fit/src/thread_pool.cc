#include "traction/fit/thread_pool.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace traction::fit {

namespace {
// Set while this thread runs bodies of a pool: a nested run is serial.
thread_local bool t_in_body = false;

void run_serially(std::size_t count, const std::function<void(std::size_t)>& body) {
  for (std::size_t i = 0; i < count; ++i) body(i);
}
}  // namespace

struct ThreadPool::State {
  std::mutex m;
  std::condition_variable wake, done;
  std::mutex busy;  // held by the one run under way
  std::vector<std::thread> workers;
  // The current run; `generation` counts runs, so a worker joins each exactly once.
  const std::function<void(std::size_t)>* body = nullptr;
  std::size_t count = 0;
  std::atomic<std::size_t> next{0};
  std::uint64_t generation = 0;
  std::size_t finished = 0;  // workers done with the current run
  bool stop = false;
  std::exception_ptr error;
  std::size_t error_index = 0;

  // Claims indices until none is left.
  void work() {
    t_in_body = true;
    for (std::size_t i = next.fetch_add(1); i < count; i = next.fetch_add(1)) {
      try {
        (*body)(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(m);
        if (!error || i < error_index) error = std::current_exception(), error_index = i;
      }
    }
    t_in_body = false;
  }

  void worker() {
    std::uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(m);
        wake.wait(lock, [&] { return stop || generation != seen; });
        if (stop) return;
        seen = generation;
      }
      work();
      const std::lock_guard<std::mutex> lock(m);
      if (++finished == workers.size()) done.notify_one();
    }
  }
};

ThreadPool::ThreadPool(int threads) : state_(std::make_unique<State>()) {
  for (int t = 1; t < threads; ++t) state_->workers.emplace_back([s = state_.get()] { s->worker(); });
}

ThreadPool::~ThreadPool() {
  {
    const std::lock_guard<std::mutex> lock(state_->m);
    state_->stop = true;
  }
  state_->wake.notify_all();
  for (std::thread& t : state_->workers) t.join();
}

int ThreadPool::threads() const noexcept { return static_cast<int>(state_->workers.size()) + 1; }

void ThreadPool::run(std::size_t count, const std::function<void(std::size_t)>& body) {
  State& s = *state_;
  std::unique_lock<std::mutex> busy(s.busy, std::defer_lock);
  if (count < 2 || s.workers.empty() || t_in_body || !busy.try_lock()) return run_serially(count, body);
  {
    const std::lock_guard<std::mutex> lock(s.m);
    s.body = &body;
    s.count = count;
    s.next = 0;
    s.finished = 0;
    s.error = nullptr;
    ++s.generation;
  }
  s.wake.notify_all();
  s.work();
  std::exception_ptr error;
  {
    std::unique_lock<std::mutex> lock(s.m);
    s.done.wait(lock, [&] { return s.finished == s.workers.size(); });
    s.body = nullptr;
    error = s.error;
  }
  if (error) std::rethrow_exception(error);
}

int ThreadPool::hardware_threads() noexcept {
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

void run_indexed(ThreadPool* pool, std::size_t count, const std::function<void(std::size_t)>& body) {
  if (pool) return pool->run(count, body);
  run_serially(count, body);
}

}  // namespace traction::fit
