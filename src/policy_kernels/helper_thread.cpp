#include "dln/policy_kernels/helper_thread.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/sysinfo.h>

#include <chrono>
#include <exception>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define DLN_PAUSE() _mm_pause()
#else
#define DLN_PAUSE() std::this_thread::yield()
#endif

namespace dln::kernels {
namespace {

constexpr uint64_t kIndexMask = 0xffff;

uint64_t generation_of(uint64_t v) { return v >> 32; }
uint32_t count_of(uint64_t v) { return static_cast<uint32_t>((v >> 16) & kIndexMask); }
uint32_t index_of(uint64_t v) { return static_cast<uint32_t>(v & kIndexMask); }

// The CPUs the calling thread may not use, when there are any: there the helper does not
// compete with the caller it helps.
void place_beside_caller(std::thread& helper) {
  cpu_set_t caller, others;
  CPU_ZERO(&caller);
  CPU_ZERO(&others);
  if (sched_getaffinity(0, sizeof(caller), &caller) != 0) return;
  const int cpus = std::min(get_nprocs_conf(), CPU_SETSIZE);
  for (int c = 0; c < cpus; ++c)
    if (!CPU_ISSET(c, &caller)) CPU_SET(c, &others);
  // a CPU outside this process's cpuset makes the call fail: the helper then keeps the caller's mask
  if (CPU_COUNT(&others) > 0) pthread_setaffinity_np(helper.native_handle(), sizeof(others), &others);
}

}  // namespace

HelperThread::HelperThread(const HelperThreadConfig& config) : config_(config) {
  if (config_.spin_us < 0) config_.spin_us = 0;
  thread_ = std::thread([this] { loop(); });
  place_beside_caller(thread_);
}

HelperThread::~HelperThread() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true);
  }
  wake_.notify_one();
  thread_.join();
}

bool HelperThread::take(uint64_t generation, int* index) {
  uint64_t v = next_.load(std::memory_order_acquire);
  while (generation_of(v) == generation && index_of(v) < count_of(v)) {
    if (next_.compare_exchange_weak(v, v + 1, std::memory_order_acq_rel, std::memory_order_acquire)) {
      *index = static_cast<int>(index_of(v));
      return true;
    }
  }
  return false;
}

void HelperThread::work(uint64_t generation) {
  int i = 0;
  while (take(generation, &i)) {
    try {
      (*fn_)(i);   // fn_ is this generation's: the caller waits for this chunk before it changes it
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex_);
      if (!helper_error_) helper_error_ = std::current_exception();
    }
    helper_chunks_.fetch_add(1, std::memory_order_relaxed);
    done_.fetch_add(1, std::memory_order_release);
  }
}

void HelperThread::loop() {
  using Clock = std::chrono::steady_clock;
  uint64_t seen = 0;
  auto idle_since = Clock::now();
  const auto spin = std::chrono::microseconds(config_.spin_us);
  while (true) {
    const uint64_t generation = generation_of(next_.load(std::memory_order_acquire));
    if (generation != seen) {
      seen = generation;
      work(generation);
      idle_since = Clock::now();
      continue;
    }
    if (stop_.load()) return;
    if (Clock::now() - idle_since < spin) {
      DLN_PAUSE();
      continue;
    }
    std::unique_lock<std::mutex> lock(mutex_);
    sleeping_.store(true);   // seq_cst, against run()'s store of next_ and load of sleeping_
    wake_.wait(lock, [&] { return stop_.load() || woken_.load() || generation_of(next_.load()) != seen; });
    sleeping_.store(false);
    woken_.store(false);
    idle_since = Clock::now();
  }
}

void HelperThread::wake() {
  if (!sleeping_.load()) return;
  std::lock_guard<std::mutex> lock(mutex_);
  woken_.store(true);
  wake_.notify_one();
}

void HelperThread::run(int n, const std::function<void(int)>& fn) {
  if (n <= 0) return;
  if (n == 1 || n > static_cast<int>(kIndexMask)) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  fn_ = &fn;
  done_.store(0, std::memory_order_relaxed);
  const uint64_t generation = ++generation_ & 0xffffffffu;
  next_.store((generation << 32) | (static_cast<uint64_t>(n) << 16));   // seq_cst: publishes fn_ too
  if (sleeping_.load()) {
    std::lock_guard<std::mutex> lock(mutex_);
    wake_.notify_one();
  }
  std::exception_ptr error;
  int i = 0;
  while (take(generation, &i)) {
    if (!error) {
      try {
        fn(i);
      } catch (...) {
        error = std::current_exception();   // the rest is taken but not run; the helper's chunks finish
      }
    }
    done_.fetch_add(1, std::memory_order_release);
  }
  while (done_.load(std::memory_order_acquire) < n) DLN_PAUSE();
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    if (!error) error = helper_error_;
    helper_error_ = nullptr;
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace dln::kernels
