#pragma once
// Termination: when a front end or optimiser must stop (conventions.md §8, OMPL's
// PlannerTerminationCondition reduced to what we need). A steady-clock deadline plus an optional
// cancel flag owned by the caller. Planners poll expired() once per iteration, so the deadline
// is honoured to within one iteration. A deadline in the past (Termination::after(0)) makes the
// first poll fail, which is how tests check deadline handling without wall-clock assertions.
#include <atomic>
#include <chrono>

namespace henav::plan {

class Termination {
 public:
  using Clock = std::chrono::steady_clock;

  // Never expires (unless `cancel` is raised).
  static Termination never(const std::atomic<bool>* cancel = nullptr) {
    return Termination(Clock::time_point::max(), cancel);
  }
  // Expires `ms` milliseconds from now; ms <= 0 is already expired.
  static Termination after(double ms, const std::atomic<bool>* cancel = nullptr) {
    const auto now = Clock::now();
    if (!(ms > 0.0)) return Termination(now, cancel);
    const auto d = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms));
    return Termination(now + d, cancel);
  }
  static Termination at(Clock::time_point deadline, const std::atomic<bool>* cancel = nullptr) {
    return Termination(deadline, cancel);
  }

  // The earlier of this deadline and now + ms, keeping this cancel flag (ms <= 0: no extra limit).
  Termination tightened(double ms) const {
    if (!(ms > 0.0)) return *this;
    Termination t = after(ms, cancel_);
    if (deadline_ < t.deadline_) t.deadline_ = deadline_;
    return t;
  }

  bool cancelled() const noexcept { return cancel_ != nullptr && cancel_->load(std::memory_order_relaxed); }
  bool timed_out() const noexcept { return has_deadline() && Clock::now() >= deadline_; }
  // Cancelled or past the deadline.
  bool expired() const noexcept { return cancelled() || timed_out(); }

  bool has_deadline() const noexcept { return deadline_ != Clock::time_point::max(); }
  Clock::time_point deadline() const noexcept { return deadline_; }
  const std::atomic<bool>* cancel_flag() const noexcept { return cancel_; }

 private:
  Termination(Clock::time_point deadline, const std::atomic<bool>* cancel) : deadline_(deadline), cancel_(cancel) {}
  Clock::time_point deadline_;
  const std::atomic<bool>* cancel_ = nullptr;
};

}  // namespace henav::plan
