// Cost per frame of the skeleton stage for a 15-segment body, as a ratio to the labeling time.
//
//   bench/skeleton_benchmark [--reps 21] [--frames 240] [--goal-us 20] [--json]
//
// Skeleton: SkeletonSolver::Solve on MakeBody15's parts (15 segments, knees and elbows hinges,
// shoulders Y-X-Y), a smooth motion at 240 Hz, all parts found; and the same with one part
// missing in every frame (the whole-skeleton Gauss-Newton fit). Labeling: label::Labeler on the
// label benchmark's 48-marker full body (ArticulatedBody::FullBody48, 10 % dropout, 2 ghosts,
// 0.5 mm noise) with the temporal prior, the studio's live setting. Figures are medians of
// interleaved repetitions (the contenders take turns within each). Exits 1 when the all-found
// cost exceeds the goal (issue 26: <= 20 us per frame). --json: one JSON line instead of the table
// (tools/bench/check.py reads it).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "ptm/label/labeler.h"
#include "ptm/label/scenes.h"
#include "ptm/skeleton/skeleton.h"
#include "ptm/skeleton/synthetic.h"

namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ptm;
  int reps = 21, frames = 240;
  double goal_us = 20.0;
  bool json = false;
  for (int k = 1; k < argc; ++k) {
    if (!std::strcmp(argv[k], "--reps") && k + 1 < argc) reps = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--frames") && k + 1 < argc) frames = std::atoi(argv[++k]);
    else if (!std::strcmp(argv[k], "--goal-us") && k + 1 < argc) goal_us = std::atof(argv[++k]);
    else if (!std::strcmp(argv[k], "--json")) json = true;
    else {
      std::fprintf(stderr, "skeleton_benchmark: unknown argument '%s' (--reps N, --frames N, --goal-us X, --json)\n",
                   argv[k]);
      return 2;
    }
  }
  if (reps < 1 || frames < 1) {
    std::fprintf(stderr, "skeleton_benchmark: --reps and --frames must be >= 1\n");
    return 2;
  }
  // Skeleton input: part poses of a smooth motion.
  std::vector<std::pair<std::string, skeleton::HingeAxis>> hinges;
  const label::BodyModel body15 = skeleton::MakeBody15(1, &hinges);
  skeleton::SkeletonOptions so;
  so.hinges = hinges;
  so.sequences = {{"lupperarm", "YXY"}, {"rupperarm", "YXY"}};
  const skeleton::Skeleton sk = skeleton::BuildSkeleton(body15, so);
  std::vector<std::vector<skeleton::PartPose>> poses;
  for (int f = 0; f < frames; ++f) {
    const double t = f / 240.0;
    std::vector<Eigen::Vector3d> q(sk.num_bones());
    for (int b = 0; b < sk.num_bones(); ++b) {
      const double a = 0.5 * std::sin(2 * 3.14159 * (0.7 + 0.05 * b) * t + b);
      q[b] = sk.bones[b].kind == skeleton::JointKind::kHinge ? Eigen::Vector3d(a, 0, 0)
                                                              : Eigen::Vector3d(a, 0.3 * a, -0.2 * a);
      if (sk.bones[b].sequence.proper()) q[b][1] = 0.8 + 0.2 * a;
    }
    poses.push_back(skeleton::PosesFromAngles(sk, Eigen::Vector3d(1000 * t, 0, 1000), q));
  }
  auto missing = poses;
  for (int f = 0; f < frames; ++f) missing[f][sk.bones[1 + f % (sk.num_bones() - 1)].part].found = false;
  // Labeling input.
  const label::ArticulatedBody body48 = label::ArticulatedBody::FullBody48(4);
  std::mt19937_64 rng(44);
  std::vector<label::Scene> scenes;
  int n = 0;
  for (int f = 0; f < frames; ++f) {
    scenes.push_back(label::MakeScene(body48.Motion(f / 240.0), rng, 0.1, 2, 0.5));
    n = std::max(n, scenes.back().num_points());
  }
  std::vector<double> xyz;
  for (const auto& s : scenes) {
    xyz.insert(xyz.end(), s.xyz.begin(), s.xyz.end());
    xyz.insert(xyz.end(), 3 * (n - s.num_points()), std::nan(""));
  }
  label::LabelerOptions lo;
  lo.use_prior = true;
  label::Labeler labeler(body48.model(), lo);
  skeleton::SkeletonSolver solver(sk);
  skeleton::SkeletonFrame out;
  std::vector<double> t_skel, t_miss, t_label;
  double sink = 0;
  int estimated = 0;
  for (int r = 0; r < reps; ++r) {
    auto t0 = Clock::now();
    label::LabelResult last;
    for (int f = 0; f < frames; ++f) {
      label::LabelResult res = labeler.Label(xyz.data() + 3 * n * f, n, f ? &last : nullptr);
      last = std::move(res);
    }
    auto t1 = Clock::now();
    solver.Reset();
    for (int f = 0; f < frames; ++f) {
      solver.Solve(poses[f].data(), &out);
      sink += out.bones.back().angles_rad[0];
    }
    auto t2 = Clock::now();
    solver.Reset();
    for (int f = 0; f < frames; ++f) {
      solver.Solve(missing[f].data(), &out);
      estimated += out.num_estimated;
    }
    auto t3 = Clock::now();
    auto us = [&](Clock::time_point a, Clock::time_point b) {
      return std::chrono::duration<double, std::micro>(b - a).count() / frames;
    };
    t_label.push_back(us(t0, t1));
    t_skel.push_back(us(t1, t2));
    t_miss.push_back(us(t2, t3));
  }
  const double label_us = Median(t_label), skel_us = Median(t_skel), miss_us = Median(t_miss);
  const bool pass = skel_us <= goal_us;
  if (json) {
    std::printf("{\"segments\": %d, \"skeleton_us\": %.4f, \"missing_us\": %.4f, \"label_us\": %.4f}\n",
                sk.num_bones(), skel_us, miss_us, label_us);
    return pass ? 0 : 1;
  }
  std::printf("skeleton stage, %d segments, %d frames x %d interleaved repetitions (medians; checksum %.3f, %d estimated)\n",
              sk.num_bones(), frames, reps, sink, estimated);
  std::printf("%-44s %10s %14s\n", "what", "us/frame", "x labeling");
  std::printf("%-44s %10.2f %14s\n", "labeling, full body 48 markers, prior", label_us, "1");
  std::printf("%-44s %10.2f %14.3f\n", "skeleton, all 15 parts found", skel_us, skel_us / label_us);
  std::printf("%-44s %10.2f %14.3f\n", "skeleton, one part missing (Gauss-Newton)", miss_us, miss_us / label_us);
  std::printf("goal: skeleton all found <= %.1f us: %s\n", goal_us, pass ? "pass" : "MISSED");
  return pass ? 0 : 1;
}
