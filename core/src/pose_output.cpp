#include "dvio/runtime/pose_output.hpp"

namespace dvio {

bool PoseRecorder::record(const State& s, long& count, std::vector<StampedPose>& poses,
                          std::vector<PoseCovariance>& covariances) {
  if (s.time <= last_t_ + 1e-6) return false;
  last_t_ = s.time;
  ++count;
  StampedPose p;
  p.t = s.time;
  p.p = s.imu.p->value();
  p.q = s.imu.q->quat();
  PoseCovariance c;
  c.t = s.time;
  c.P_rot = s.covariance().block<3, 3>(0, 0);
  c.P_pos = s.covariance().block<3, 3>(3, 3);
  if (keep_) {
    poses.push_back(p);
    covariances.push_back(c);
  }
  if (sink_) sink_(p, c);
  return true;
}

}  // namespace dvio
