// CurveHistory: the learning curve of a running learner, for the dashboard: one point per
// exact check, kept in bounded memory however long the run.
//
// When it holds `capacity` points it drops every other one (the first and the newest
// stay), so a long run keeps an evenly thinned curve of at least capacity / 2 points;
// `total()` keeps counting every point ever added, so a reader can ask for what is new
// since the last total it saw (PointsFrom(total)). Thread-safe: every method may be called from any
// thread.
#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

namespace taxirl {

struct CurvePoint {
  int64_t sequence = 0;  // set by Add: how many points were added before this one
  double seconds = 0.0;
  int64_t env_steps = 0;
  int64_t updates = 0;
  double score = 0.0;  // exact, of the greedy policy
  double gap = 0.0;
  double optimal_action_share = 0.0;
  double sampled_return = 0.0;    // mean return of the episodes since the previous check
  double steps_per_second = 0.0;  // since the previous point
};

class CurveHistory {
 public:
  // `capacity` >= 2.
  explicit CurveHistory(size_t capacity = 2048) : capacity_(capacity < 2 ? 2 : capacity) {}

  void Add(CurvePoint point) {
    std::lock_guard<std::mutex> lock(mutex_);
    point.sequence = total_;
    if (points_.size() == capacity_) {
      std::vector<CurvePoint> thinned;
      for (size_t i = 0; i < points_.size(); i += 2) thinned.push_back(points_[i]);
      points_ = std::move(thinned);
    }
    points_.push_back(point);
    ++total_;
  }

  // The points kept whose sequence is at least `first` (0: all), oldest first.
  std::vector<CurvePoint> PointsFrom(int64_t first) const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<CurvePoint> out;
    for (const CurvePoint& p : points_) {
      if (p.sequence >= first) out.push_back(p);
    }
    return out;
  }

  // Points ever added (not only those kept).
  int64_t total() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return total_;
  }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;  // guards points_, total_
  std::vector<CurvePoint> points_;
  int64_t total_ = 0;
};

}  // namespace taxirl
