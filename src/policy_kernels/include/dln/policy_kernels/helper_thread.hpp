// A second thread for the policy's large kernels (batch 1, on a machine whose other core
// idles while the controller computes its answer).
//
// HelperThread::run(n, fn) calls fn(i) once for every i < n, shared between the calling
// thread and the helper: each takes the next index from one atomic counter, so the caller
// never waits for a helper that is late or asleep; it waits only for chunks the helper has
// already taken. Each output element is computed by exactly one thread with the same
// arithmetic as without the helper, so results are bit-identical (tests check it).
//
// The helper spins for `spin_us` after a run (the kernels of one forward pass follow each
// other within microseconds), then sleeps on a condition variable until the next run. It
// runs on the CPUs the caller's affinity mask leaves out, when there are any (a controller
// pinned to one core: the helper takes the others), otherwise on the caller's.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace dln::kernels {

struct HelperThreadConfig {
  int spin_us = 100;   // us of busy-waiting for the next run before sleeping (>= 0)
};

class HelperThread {
 public:
  explicit HelperThread(const HelperThreadConfig& config = {});
  ~HelperThread();
  HelperThread(const HelperThread&) = delete;
  HelperThread& operator=(const HelperThread&) = delete;

  // fn(i) for i in [0, n); returns when all are done. Not reentrant: one caller at a time
  // (the kernels of one forward pass). An exception from fn, on either thread, is rethrown
  // here once every chunk taken has finished (the chunks after it are skipped).
  void run(int n, const std::function<void(int)>& fn);

  // Wakes a sleeping helper ahead of the first run() of a forward pass, so that its wake-up
  // (tens of microseconds on an idle core) overlaps the caller's serial work before it.
  void wake();

  // Chunks the helper thread ran since construction (tests: the helper really took part).
  uint64_t helper_chunks() const { return helper_chunks_.load(std::memory_order_relaxed); }

 private:
  // next_ packs (generation << 32) | (n << 16) | next index: a thread takes an index only by a
  // compare-exchange on the generation it read, so a late helper cannot take an index of a
  // later run.
  bool take(uint64_t generation, int* index);
  void loop();
  void work(uint64_t generation);

  HelperThreadConfig config_;
  std::atomic<uint64_t> next_{0};
  std::atomic<int> done_{0};
  std::atomic<bool> sleeping_{false};
  std::atomic<bool> woken_{false};   // wake() ahead of a run: spin again
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> helper_chunks_{0};
  const std::function<void(int)>* fn_ = nullptr;
  uint64_t generation_ = 0;   // the caller's
  std::mutex mutex_;
  std::condition_variable wake_;
  std::mutex error_mutex_;
  std::exception_ptr helper_error_;   // the first exception of a helper chunk, rethrown by run()
  std::thread thread_;
};

}  // namespace dln::kernels
