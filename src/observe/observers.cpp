#include "observe/observers.hpp"

#include <algorithm>
#include <cmath>

namespace chute {

Observers::Observers(const Scene& s, double chute_length, std::size_t n)
    : profile_scene_(s.profiles), cluster_scene_(s.clusters), regime_scene_(s.regime), n_(n), length_(chute_length) {
  const double r = s.particles.radius;
  if (s.profiles.interval > 0) {
    const auto bins = static_cast<long>(std::ceil(s.profiles.height_R / s.profiles.bin_width_R - 1e-9));
    profiles_ = std::make_unique<ProfileAccumulator>(s.profiles.bin_width_R * r, std::max(1L, bins), chute_length);
  }
  if (s.clusters.interval > 0)
    clusters_ = std::make_unique<ClusterTracker>(s.clusters.lambda, s.clusters.min_steps, s.clusters.check_interval,
                                                 chute_length);
  if (s.regime.steady_tolerance > 0)
    steady_ = std::make_unique<SteadyStateDetector>(s.regime.steady_window, s.regime.steady_tolerance);
}

std::string Observers::describe() const {
  std::string out;
  auto add = [&](const char* name) { out += (out.empty() ? "" : ", ") + std::string(name); };
  if (profiles_) add("profiles");
  if (clusters_) add("clusters");
  if (regime_scene_.detect_kink) add("kink");
  if (steady_) add("steady-state");
  return out.empty() ? "none" : out;
}

void Observers::begin(RunWriter& writer) const {
  if (profiles_) {
    ProfileHeader h;
    h.bin_edges = profiles_->bin_edges();
    h.interval = profile_scene_.interval;
    h.average = profile_scene_.average;
    h.has_cluster_density = clusters_ != nullptr;
    writer.begin_profiles(h);
  }
  if (clusters_)
    writer.begin_clusters({cluster_scene_.lambda, cluster_scene_.min_steps, cluster_scene_.check_interval,
                           cluster_scene_.interval});
}

long Observers::next_due(long step) const {
  long next = std::numeric_limits<long>::max();
  if (profiles_) next = std::min(next, next_multiple(step, profile_scene_.interval));
  if (clusters_) next = std::min(next, next_multiple(step, cluster_scene_.check_interval));
  return next;
}

void Observers::observe(const Discs& d, long step, double time, RunWriter& writer) {
  if (clusters_ && step % cluster_scene_.check_interval == 0) clusters_->check(d, step);
  const bool cluster_frame_due = clusters_ && step % cluster_scene_.interval == 0;
  const bool profile_due = profiles_ && step % profile_scene_.interval == 0;
  if (clusters_ && (cluster_frame_due || profile_due) && labels_step_ != step) {
    labels_ = clusters_->labels(d.size());
    labels_step_ = step;
  }
  if (cluster_frame_due) {
    ClusterFrame f;
    f.step = step;
    f.time = time;
    f.cluster_id = labels_.cluster_id.data();
    f.sizes = labels_.sizes;
    writer.append_clusters(f);
  }
  if (profile_due) {
    static const std::vector<std::uint8_t> kNoClusters;
    profiles_->add(d, step, time, clusters_ ? labels_.in_cluster : kNoClusters);
    if (profiles_->sums().samples >= profile_scene_.average) {
      const ProfileSums& sums = profiles_->sums();
      const ProfileMeans m = profiles_->means();
      ProfileRecord r;
      r.step = sums.last_step;
      r.window_start = sums.first_time;
      r.window_end = sums.last_time;
      r.time = 0.5 * (sums.first_time + sums.last_time);
      r.samples = sums.samples;
      r.above_top = sums.above_top;
      r.area_fraction = m.area_fraction;
      r.number_density = m.number_density;
      r.mean_count = m.mean_count;
      r.velocity_x = m.velocity_x;
      r.velocity_y = m.velocity_y;
      r.temperature = m.temperature;
      r.cluster_density = m.cluster_density;
      writer.append_profile(r);
      profiles_->reset();
    }
  }
}

bool Observers::on_energy(const EnergySample& e) {
  const double kinetic = e.kinetic_translational + e.kinetic_rotational;
  if (regime_scene_.detect_kink) {
    kink_time_.push_back(e.time);
    kink_energy_.push_back(kinetic);
  }
  if (steady_ && !steady_->reached() && steady_->add(e.time, kinetic)) steady_step_ = e.step;
  return steady_ && steady_->reached() && regime_scene_.stop_at_steady;
}

std::optional<RegimeRecord> Observers::regime(double dt) const {
  if (!regime_scene_.detect_kink && !steady_) return std::nullopt;
  RegimeRecord r;
  r.kink_searched = regime_scene_.detect_kink;
  r.kink_after_time = regime_scene_.kink_after_time;
  r.kink_min_slope_ratio = regime_scene_.kink_min_slope_ratio;
  r.kink_min_sharpness = regime_scene_.kink_min_sharpness;
  if (regime_scene_.detect_kink) {
    KinkCriteria c;
    c.after_time = regime_scene_.kink_after_time;
    c.min_slope_ratio = regime_scene_.kink_min_slope_ratio;
    c.min_sharpness = regime_scene_.kink_min_sharpness;
    const KinkResult k = detect_kink(kink_time_, kink_energy_, c);
    r.kink_detected = k.detected;
    r.kink_time = k.time;
    r.kink_step = k.sharpness > 0 ? std::lround(k.time / dt) : -1;  // the best break, detected or not
    r.slope_before = k.slope_before;
    r.slope_after = k.slope_after;
    r.sharpness = k.sharpness;
  }
  r.steady_searched = steady_ != nullptr;
  r.steady_tolerance = regime_scene_.steady_tolerance;
  r.steady_window = regime_scene_.steady_window;
  if (steady_) {
    r.steady_reached = steady_->reached();
    r.steady_step = steady_step_;
    r.steady_time = steady_->reached_time();
    r.last_change = steady_->last_change();
  }
  return r;
}

}  // namespace chute
