// Labeling benchmarks against the paper (Kurihara et al. 2002, Tables 1 and 3, Pentium III 1 GHz)
// and against method = kReference (the paper's algorithm as written) on this machine.
//
//   bench/label_benchmark                      # every benchmark, then the comparison tables
//   bench/label_benchmark --benchmark_filter=Table1
//
// Table 1: six congruent polyhedra of 4..7 markers in scenes of 24..42 markers, no links.
// Table 3: 20 markers on 5 asymmetric parts (10% dropout, 2 ghosts, 0.5 mm noise).
// Full body: 48 markers on 15 parts, 10% dropout, 2 ghosts, 0.5 mm noise, with and without the
// temporal prior (a smooth motion sampled at 240 Hz, the paper's cameras run at 262 fps), and a
// run (40-50 mm per frame) with the prior's tracks predicted by each part's motion or not.
#include <algorithm>
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "ptm/label/labeler.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

std::map<std::string, double> g_us;  // benchmark name -> microseconds per frame

struct Frames {
  std::vector<double> xyz;
  int num_frames = 0, n = 0;
};

// Frames padded with NaN rows to a common row count.
Frames Pack(const std::vector<Scene>& scenes) {
  Frames f;
  for (const Scene& s : scenes) f.n = std::max(f.n, s.num_points());
  for (const Scene& s : scenes) {
    f.xyz.insert(f.xyz.end(), s.xyz.begin(), s.xyz.end());
    f.xyz.insert(f.xyz.end(), 3 * (f.n - s.num_points()), std::nan(""));
  }
  f.num_frames = static_cast<int>(scenes.size());
  return f;
}

void RunFrames(benchmark::State& state, Labeler& lab, const Frames& frames, bool prior) {
  size_t f = 0;
  LabelResult last;
  bool have_last = false;
  int64_t count = 0;
  for (auto _ : state) {
    LabelResult r = lab.Label(frames.xyz.data() + 3 * frames.n * f, frames.n, prior && have_last ? &last : nullptr);
    benchmark::DoNotOptimize(r.assignment.data());
    if (prior) {
      last = std::move(r);
      have_last = true;
    }
    if (++f == static_cast<size_t>(frames.num_frames)) {
      f = 0;
      have_last = false;  // the sequence restarts: no prior across the wrap
    }
    ++count;
  }
  state.SetItemsProcessed(count);
}

void RunBatch(benchmark::State& state, Labeler& lab, const Frames& frames) {
  for (auto _ : state) {
    auto rs = lab.LabelBatch(frames.xyz.data(), frames.num_frames, frames.n);
    benchmark::DoNotOptimize(rs.data());
  }
  state.SetItemsProcessed(state.iterations() * frames.num_frames);
}

const int kCells[][2] = {{4, 24}, {4, 30}, {4, 36}, {4, 42}, {5, 30}, {5, 36},
                         {5, 42}, {6, 36}, {6, 42}, {7, 42}};
const double kPaperMs[] = {1.54, 2.29, 3.08, 4.00, 7.81, 7.85, 10.2, 16.6, 21.2, 45.7};
// The paper's Table 2: the same cells on its cluster, the six part searches on six processors.
const double kPaperParallelMs[] = {0.340, 0.460, 0.600, 0.760, 1.41, 1.41, 1.81, 2.89, 3.69, 7.70};
// The heavy cells (6x6/36, 6x6/42, 7x6/42), where 2 threads must give >= 1.7x (issue 5).
bool Heavy(int c) { return c >= 7; }

std::string CellName(int m, int n) { return std::to_string(m) + "x6/" + std::to_string(n); }

void RegisterAll() {
  // Table 1 cells: one scene per cell (different random placements per seed), fast and reference.
  for (int c = 0; c < 10; ++c) {
    const int m = kCells[c][0], n = kCells[c][1];
    std::vector<Scene> scenes;
    const Table1Case base = MakeTable1Case(m, n, 1000 * m + n);
    scenes.push_back(base.scene);
    auto frames = std::make_shared<Frames>(Pack(scenes));
    auto fast = std::make_shared<Labeler>(base.model, LabelerOptions{});
    LabelerOptions ro;
    ro.method = Method::kReference;
    ro.max_nodes = int64_t{1} << 40;
    auto ref = std::make_shared<Labeler>(base.model, ro);
    LabelerOptions two;
    two.num_threads = 2;
    LabelerOptions two_forced = two;
    two_forced.parallel_min_us = 0;  // the pool for every frame
    auto fast2_forced = std::make_shared<Labeler>(base.model, two_forced);
    LabelerOptions unshared;
    unshared.share_searches = false;
    auto fast_unshared = std::make_shared<Labeler>(base.model, unshared);
    auto fast2 = std::make_shared<Labeler>(base.model, two);
    // The paper's design on 2 threads: every part searched on its own (unshared), the part
    // searches on the pool; or the paper's method itself (reference), whose frame is nearly all
    // exhaustive combination, which goes to the pool in chunks.
    LabelerOptions unshared2 = unshared;
    unshared2.num_threads = 2;
    unshared2.parallel_min_us = 0;
    auto fast_unshared2 = std::make_shared<Labeler>(base.model, unshared2);
    LabelerOptions ro2 = ro;
    ro2.num_threads = 2;
    ro2.parallel_min_us = 0;
    auto ref2 = std::make_shared<Labeler>(base.model, ro2);
    const std::string cell = CellName(m, n);
    benchmark::RegisterBenchmark(("Table1/fast/" + cell).c_str(), [=](benchmark::State& st) {
      RunFrames(st, *fast, *frames, false);
    });
    benchmark::RegisterBenchmark(("Table1/fast_unshared/" + cell).c_str(), [=](benchmark::State& st) {
      RunFrames(st, *fast_unshared, *frames, false);
    });
    benchmark::RegisterBenchmark(("Table1/reference/" + cell).c_str(), [=](benchmark::State& st) {
      RunFrames(st, *ref, *frames, false);
    });
    // Two threads inside one frame (part searches on the pool) and across frames (batch).
    benchmark::RegisterBenchmark(("Table1/fast_2threads_parts/" + cell).c_str(), [=](benchmark::State& st) {
      RunFrames(st, *fast2, *frames, false);
    });
    benchmark::RegisterBenchmark(("Table1/fast_2threads_forced/" + cell).c_str(), [=](benchmark::State& st) {
      RunFrames(st, *fast2_forced, *frames, false);
    });
    benchmark::RegisterBenchmark(("Table1/fast_unshared_2threads/" + cell).c_str(), [=](benchmark::State& st) {
      RunFrames(st, *fast_unshared2, *frames, false);
    });
    benchmark::RegisterBenchmark(("Table1/reference_2threads/" + cell).c_str(), [=](benchmark::State& st) {
      RunFrames(st, *ref2, *frames, false);
    });
    std::vector<Scene> many(64, base.scene);
    auto batch = std::make_shared<Frames>(Pack(many));
    benchmark::RegisterBenchmark(("Table1/batch_1thread/" + cell).c_str(), [=](benchmark::State& st) {
      RunBatch(st, *fast, *batch);
    });
    benchmark::RegisterBenchmark(("Table1/batch_2threads/" + cell).c_str(), [=](benchmark::State& st) {
      RunBatch(st, *fast2, *batch);
    });
  }
  // Table 3 and the full body: 200 frames each.
  {
    const ArticulatedBody body = ArticulatedBody::Table3(3);
    std::mt19937_64 rng(33);
    std::vector<Scene> scenes;
    for (int f = 0; f < 200; ++f) scenes.push_back(body.Sample(rng, 0.1, 2, 0.5));
    auto frames = std::make_shared<Frames>(Pack(scenes));
    auto fast = std::make_shared<Labeler>(body.model(), LabelerOptions{});
    LabelerOptions ro;
    ro.method = Method::kReference;
    auto ref = std::make_shared<Labeler>(body.model(), ro);
    benchmark::RegisterBenchmark("Table3/fast", [=](benchmark::State& st) { RunFrames(st, *fast, *frames, false); });
    benchmark::RegisterBenchmark("Table3/reference", [=](benchmark::State& st) { RunFrames(st, *ref, *frames, false); });
  }
  {
    const ArticulatedBody body = ArticulatedBody::FullBody48(4);
    std::mt19937_64 rng(44);
    std::vector<Scene> random_poses, motion;
    for (int f = 0; f < 200; ++f) random_poses.push_back(body.Sample(rng, 0.1, 2, 0.5));
    for (int f = 0; f < 240; ++f) motion.push_back(MakeScene(body.Motion(f / 240.0), rng, 0.1, 2, 0.5));
    // A run: the same motion at 100 Hz carried along at 4 m/s more (40-50 mm per frame, beyond
    // the 25 mm track radius), with tracks predicted by each part's motion or where they were.
    std::vector<Scene> run;
    for (int f = 0; f < 240; ++f) {
      std::vector<Eigen::Vector3d> w = body.Motion(f / 100.0);
      for (Eigen::Vector3d& x : w) x += Eigen::Vector3d(40.0 * f, 0, 0);
      run.push_back(MakeScene(w, rng, 0.1, 2, 0.5));
    }
    auto frames = std::make_shared<Frames>(Pack(random_poses));
    auto seq = std::make_shared<Frames>(Pack(motion));
    auto running = std::make_shared<Frames>(Pack(run));
    LabelerOptions standing_opt;
    standing_opt.predict_motion = false;
    auto standing = std::make_shared<Labeler>(body.model(), standing_opt);
    auto fast = std::make_shared<Labeler>(body.model(), LabelerOptions{});
    benchmark::RegisterBenchmark("FullBody48/run_prior", [=](benchmark::State& st) { RunFrames(st, *fast, *running, true); });
    benchmark::RegisterBenchmark("FullBody48/run_prior_standing", [=](benchmark::State& st) {
      RunFrames(st, *standing, *running, true);
    });
    benchmark::RegisterBenchmark("FullBody48/no_prior", [=](benchmark::State& st) { RunFrames(st, *fast, *frames, false); });
    benchmark::RegisterBenchmark("FullBody48/motion_no_prior", [=](benchmark::State& st) { RunFrames(st, *fast, *seq, false); });
    benchmark::RegisterBenchmark("FullBody48/motion_prior", [=](benchmark::State& st) { RunFrames(st, *fast, *seq, true); });
    // The part searches on 2 threads for every frame (parallel_min_us = 0): 14 distinct parts.
    LabelerOptions two;
    two.num_threads = 2;
    two.parallel_min_us = 0;
    auto fast2 = std::make_shared<Labeler>(body.model(), two);
    benchmark::RegisterBenchmark("FullBody48/no_prior_2threads", [=](benchmark::State& st) { RunFrames(st, *fast2, *frames, false); });
  }
}

class Collector : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.run_type != Run::RT_Iteration || r.iterations == 0) continue;
      // Microseconds per frame: from items/s when the benchmark counts frames.
      const double sec_per_iter = r.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(r.time_unit);
      auto it = r.counters.find("items_per_second");
      const double us = (it != r.counters.end() && it->second.value > 0) ? 1e6 / it->second.value : sec_per_iter * 1e6;
      // With --benchmark_repetitions=N the tables use the fastest repetition: on a shared
      // machine the minimum is the figure least disturbed by other load.
      auto [pos, fresh] = g_us.emplace(r.benchmark_name(), us);
      if (!fresh) pos->second = std::min(pos->second, us);
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

double Get(const std::string& name) {
  auto it = g_us.find(name);
  return it == g_us.end() ? -1.0 : it->second;
}

void PrintTables() {
  std::printf("\nTable 1 (serial, one frame, microseconds; paper: Pentium III 1 GHz). unshared: the six identical\n"
              "parts searched six times (share_searches = false); x_paper and x_ref use fast_us.\n");
  std::printf("2thr_parts_x: Label() with 2 threads (the pool only for frames of >= parallel_min_us, 60 us, back to back);\n"
              "2thr_forced_x: the pool for every frame (parallel_min_us = 0); 2thr_batch_x: LabelBatch, frames on 2 threads.\n");
  std::printf("%-8s %10s %10s %12s %12s %10s %10s %14s %14s %14s\n", "cell", "paper_us", "fast_us", "unshared_us",
              "reference_us", "x_paper", "x_ref", "2thr_parts_x", "2thr_forced_x", "2thr_batch_x");
  for (int c = 0; c < 10; ++c) {
    const std::string cell = CellName(kCells[c][0], kCells[c][1]);
    const double fast = Get("Table1/fast/" + cell), ref = Get("Table1/reference/" + cell);
    const double par = Get("Table1/fast_2threads_parts/" + cell);
    const double forced = Get("Table1/fast_2threads_forced/" + cell);
    const double uns = Get("Table1/fast_unshared/" + cell);
    const double b1 = Get("Table1/batch_1thread/" + cell), b2 = Get("Table1/batch_2threads/" + cell);
    if (fast <= 0) continue;
    std::printf("%-8s %10.0f %10.2f %12.2f %12.1f %10.0f %10.1f %14.2f %14.2f %14.2f\n", cell.c_str(), kPaperMs[c] * 1e3, fast, uns,
                ref, kPaperMs[c] * 1e3 / fast, ref > 0 ? ref / fast : 0.0, par > 0 ? fast / par : 0.0,
                forced > 0 ? fast / forced : 0.0, b2 > 0 ? b1 / b2 : 0.0);
  }
  std::printf("\nTable 1 on 2 threads, one frame, the paper's way: unshared_2thr_x = unshared_us / unshared on 2\n"
              "threads (each part searched on its own, the searches on the pool); reference_2thr_x = reference_us /\n"
              "reference on 2 threads (the paper's method: its part searches and its exhaustive combination, in\n"
              "chunks, on the pool). paper_6cpu_x: the paper's Table 1 / Table 2, six processors. The fast method\n"
              "searches the six identical parts once, so it has no part searches to split (2thr_forced_x above).\n"
              "Goal: >= 1.7x on 2 threads in the heavy cells (*).\n");
  std::printf("%-9s %12s %16s %12s %16s %14s\n", "cell", "unshared_us", "unshared_2thr_x", "reference_us",
              "reference_2thr_x", "paper_6cpu_x");
  for (int c = 0; c < 10; ++c) {
    const std::string cell = CellName(kCells[c][0], kCells[c][1]);
    const double uns = Get("Table1/fast_unshared/" + cell), uns2 = Get("Table1/fast_unshared_2threads/" + cell);
    const double ref = Get("Table1/reference/" + cell), ref2 = Get("Table1/reference_2threads/" + cell);
    if (uns <= 0 && ref <= 0) continue;
    std::printf("%-9s %12.2f %16.2f %12.1f %16.2f %14.2f\n", (cell + (Heavy(c) ? "*" : "")).c_str(), uns,
                uns2 > 0 ? uns / uns2 : 0.0, ref, ref2 > 0 ? ref / ref2 : 0.0, kPaperMs[c] / kPaperParallelMs[c]);
  }
  const double t3 = Get("Table3/fast"), t3r = Get("Table3/reference");
  if (t3 > 0)
    std::printf("\nTable 3 (20 markers, 5 parts): paper 310 us, fast %.2f us (x%.0f), reference %.1f us (x%.1f), goal <= 10 us\n",
                t3, 310.0 / t3, t3r, t3r / t3);
  const double fb = Get("FullBody48/no_prior"), fbm = Get("FullBody48/motion_no_prior"), fbp = Get("FullBody48/motion_prior");
  if (fb > 0)
    std::printf("Full body 48 markers, 10%% dropout, 2 ghosts: random poses %.2f us (goal <= 30), motion %.2f us, "
                "motion with prior %.2f us (goal <= 10)\n",
                fb, fbm, fbp);
  const double fb2 = Get("FullBody48/no_prior_2threads");
  if (fb > 0 && fb2 > 0)
    std::printf("Full body 48, random poses on 2 threads (the part searches on the pool for every frame): %.2f us (x%.2f)\n",
                fb2, fb / fb2);
  const double run = Get("FullBody48/run_prior"), run_still = Get("FullBody48/run_prior_standing");
  if (run > 0 && run_still > 0)
    std::printf("Full body running (40-50 mm per frame) with prior: %.2f us with predicted tracks, %.2f us with tracks "
                "where the parts were (x%.2f)\n",
                run, run_still, run_still / run);
}

}  // namespace
}  // namespace ptm::label

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  ptm::label::RegisterAll();
  ptm::label::Collector reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  ptm::label::PrintTables();
  benchmark::Shutdown();
  return 0;
}
