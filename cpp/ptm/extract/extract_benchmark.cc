// Four-way extraction benchmark on the same 512x512 frames with 48 markers (3-10 px across,
// background 6 DN, noise sigma 2 DN), one core. Every contender runs twice, with the argument
// the number of distinct frames it cycles through:
//   /2  2 frames = 512 KiB: the frames stay in a 1 MiB L2 ("the frame in cache", the goal)
//   /8  8 frames = 2 MiB: each frame comes from L3 (closer to a live camera's fresh DMA buffer)
// Contenders:
//   (a) ptm::MarkerExtractor (adaptive threshold, centroids, merged check)
//   (b) OpenCV cv::threshold + cv::findContours + cv::moments per contour
//   (c) cv::SimpleBlobDetector with its default parameters
//   (d) cv::minMaxLoc: one read pass over the image (the memory floor)
// After the Google Benchmark table it prints the ratios the issue asks for (CPU time, so that
// other load on a shared machine does not distort them).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "ptm/extract/extract.h"
#include "ptm/extract/render_testing.h"

namespace {

constexpr int kSize = 512;
constexpr int kFrames = 8;       // frames rendered; a benchmark cycles through the first range(0)
constexpr int kCachedFrames = 2;  // 512 KiB: L2-resident

const std::vector<std::vector<uint8_t>>& Frames() {
  static const std::vector<std::vector<uint8_t>> frames = [] {
    std::vector<std::vector<uint8_t>> f;
    for (int i = 0; i < kFrames; ++i) {
      const auto disks = ptm::testing::RandomDisks(kSize, kSize, 48, 3.0, 10.0, 150.0, 10 + i);
      f.push_back(ptm::testing::RenderDisks(kSize, kSize, kSize, disks, 6.0, 2.0, 100 + i, 4));
    }
    return f;
  }();
  return frames;
}

cv::Mat AsMat(const std::vector<uint8_t>& img) {
  return cv::Mat(kSize, kSize, CV_8UC1, const_cast<uint8_t*>(img.data()));
}

void BM_a_Ours(benchmark::State& state) {
  const auto& frames = Frames();
  ptm::MarkerExtractor ex;
  std::vector<ptm::Blob> blobs;
  const size_t nf = static_cast<size_t>(state.range(0));
  size_t i = 0, n = 0;
  for (auto _ : state) {
    const auto& f = frames[i++ % nf];
    ex.Extract(ptm::ImageView{f.data(), kSize, kSize, kSize}, &blobs);
    n += blobs.size();
    benchmark::DoNotOptimize(blobs.data());
  }
  state.counters["blobs"] = double(n) / state.iterations();
}

void BM_b_OpenCvThresholdContoursMoments(benchmark::State& state) {
  const auto& frames = Frames();
  cv::Mat bin;
  std::vector<std::vector<cv::Point>> contours;
  const size_t nf = static_cast<size_t>(state.range(0));
  size_t i = 0, n = 0;
  for (auto _ : state) {
    const cv::Mat img = AsMat(frames[i++ % nf]);
    cv::threshold(img, bin, 18, 255, cv::THRESH_BINARY);
    cv::findContours(bin, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    double sx = 0;
    for (const auto& c : contours) {
      const cv::Moments m = cv::moments(c);
      if (m.m00 > 0) sx += m.m10 / m.m00;
    }
    n += contours.size();
    benchmark::DoNotOptimize(sx);
  }
  state.counters["blobs"] = double(n) / state.iterations();
}

// (b') the same with intensity moments of each blob's bounding box in the grey image (the
// centroid ours computes); reported for reference, the goal is judged against the cheaper (b).
void BM_b2_OpenCvThresholdContoursGreyMoments(benchmark::State& state) {
  const auto& frames = Frames();
  cv::Mat bin;
  std::vector<std::vector<cv::Point>> contours;
  const size_t nf = static_cast<size_t>(state.range(0));
  size_t i = 0, n = 0;
  for (auto _ : state) {
    const cv::Mat img = AsMat(frames[i++ % nf]);
    cv::threshold(img, bin, 18, 255, cv::THRESH_BINARY);
    cv::findContours(bin, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    double sx = 0;
    for (const auto& c : contours) {
      const cv::Rect r = cv::boundingRect(c) & cv::Rect(0, 0, kSize, kSize);
      const cv::Moments m = cv::moments(img(r));
      if (m.m00 > 0) sx += r.x + m.m10 / m.m00;
    }
    n += contours.size();
    benchmark::DoNotOptimize(sx);
  }
  state.counters["blobs"] = double(n) / state.iterations();
}

void BM_c_OpenCvSimpleBlobDetectorDefault(benchmark::State& state) {
  const auto& frames = Frames();
  cv::Ptr<cv::SimpleBlobDetector> det = cv::SimpleBlobDetector::create();
  std::vector<cv::KeyPoint> kps;
  const size_t nf = static_cast<size_t>(state.range(0));
  size_t i = 0, n = 0;
  for (auto _ : state) {
    det->detect(AsMat(frames[i++ % nf]), kps);
    n += kps.size();
    benchmark::DoNotOptimize(kps.data());
  }
  // Default parameters look for dark blobs (blobColor = 0), so few of the markers are returned;
  // the issue asks for the defaults as the cost baseline.
  state.counters["blobs"] = double(n) / state.iterations();
}

void BM_d_OpenCvMinMaxLoc(benchmark::State& state) {
  const auto& frames = Frames();
  const size_t nf = static_cast<size_t>(state.range(0));
  size_t i = 0;
  for (auto _ : state) {
    double mn, mx;
    cv::Point pmn, pmx;
    cv::minMaxLoc(AsMat(frames[i++ % nf]), &mn, &mx, &pmn, &pmx);
    benchmark::DoNotOptimize(mx);
  }
}

// Each contender is repeated and judged by its fastest repetition (CPU time): on a shared machine
// the minimum is the figure least disturbed by other load, and all four get the same treatment.
constexpr int kRepetitions = 5;
double MinOf(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
#define PTM_EXTRACT_BENCHMARK(fn)                                                     \
  BENCHMARK(fn)->Arg(kCachedFrames)->Arg(kFrames)->Repetitions(kRepetitions)->        \
      ComputeStatistics("min", MinOf)->DisplayAggregatesOnly(true)
PTM_EXTRACT_BENCHMARK(BM_a_Ours);
PTM_EXTRACT_BENCHMARK(BM_b_OpenCvThresholdContoursMoments);
PTM_EXTRACT_BENCHMARK(BM_b2_OpenCvThresholdContoursGreyMoments);
PTM_EXTRACT_BENCHMARK(BM_c_OpenCvSimpleBlobDetectorDefault);
PTM_EXTRACT_BENCHMARK(BM_d_OpenCvMinMaxLoc);

// Records the CPU time per iteration of each benchmark (the fastest repetition; a single run
// if repetitions are turned off) for the ratio table.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> us;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const bool single = r.run_type == Run::RT_Iteration && r.repetitions <= 1;
      const bool min = r.run_type == Run::RT_Aggregate && r.aggregate_name == "min";
      if (!(single || min) || r.iterations == 0) continue;
      us[r.run_name.function_name + "/" + r.run_name.args] = r.GetAdjustedCPUTime() *
                             (r.time_unit == benchmark::kNanosecond ? 1e-3 : 1.0);
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core, as the issue asks
  benchmark::Initialize(&argc, argv);
  RatioReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  auto get = [&](const char* name) {
    auto it = rep.us.find(name);
    return it == rep.us.end() ? 0.0 : it->second;
  };
  std::printf("\nExtraction, 512x512 frame, 48 markers, one core, CPU time, fastest of %d "
              "repetitions (AVX2 path: %s)\n",
              kRepetitions, ptm::CpuHasAvx2() ? "yes" : "no");
  for (const int nf : {kCachedFrames, kFrames}) {
    const std::string suffix = "/" + std::to_string(nf);
    auto at = [&](const char* name) { return get((std::string(name) + suffix).c_str()); };
    const double a = at("BM_a_Ours"), b = at("BM_b_OpenCvThresholdContoursMoments"),
                 b2 = at("BM_b2_OpenCvThresholdContoursGreyMoments"),
                 c = at("BM_c_OpenCvSimpleBlobDetectorDefault"), d = at("BM_d_OpenCvMinMaxLoc");
    if (a <= 0) continue;
    std::printf("%d frames cycled (%d KiB, %s):\n", nf, nf * kSize * kSize / 1024,
                nf == kCachedFrames ? "L2-resident: the issue's 'frame in cache'" : "from L3");
    std::printf("  (a) ours                         %9.2f us   goal <= 15 us\n", a);
    std::printf("  (b) threshold+findContours+moments %7.2f us   (b)/(a) = %6.1fx  goal >= 5x\n", b, b / a);
    std::printf("  (b') same, grey-level ROI moments  %7.2f us   (b')/(a) = %5.1fx  (reference)\n", b2, b2 / a);
    std::printf("  (c) SimpleBlobDetector defaults  %9.2f us   (c)/(a) = %6.1fx  goal >= 20x\n", c, c / a);
    std::printf("  (d) minMaxLoc read pass          %9.2f us   (a)/(d) = %6.2fx  goal <= 5x\n", d, d > 0 ? a / d : 0.0);
  }
  benchmark::Shutdown();
  return 0;
}
