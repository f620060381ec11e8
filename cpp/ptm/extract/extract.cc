#include "ptm/extract/extract.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#if defined(__x86_64__) || defined(_M_X64)
#include <immintrin.h>
#define PTM_X86 1
#endif

namespace ptm {

bool ImageView::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (data == nullptr) return fail("image: data is null");
  if (width <= 0 || height <= 0) {
    return fail("image: size " + std::to_string(width) + "x" + std::to_string(height) +
                " is not positive");
  }
  if (stride_bytes < width) {
    return fail("image: stride_bytes " + std::to_string(stride_bytes) + " < width " +
                std::to_string(width));
  }
  return true;
}

bool ExtractOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "ExtractOptions: " + m;
    return false;
  };
  if (threshold_dn < 1 || threshold_dn > 255)
    return fail("threshold_dn = " + std::to_string(threshold_dn) + " not in [1, 255]");
  if (!(threshold_k_sigma > 0)) return fail("threshold_k_sigma must be > 0");
  if (!(min_contrast_dn >= 1)) return fail("min_contrast_dn must be >= 1");
  if (!(background_smoothing > 0 && background_smoothing <= 1))
    return fail("background_smoothing must be in (0, 1]");
  if (background_row_step < 1 || background_col_step < 1)
    return fail("background sampling steps must be >= 1");
  if (min_area_px < 1) return fail("min_area_px must be >= 1");
  if (max_area_px < min_area_px) return fail("max_area_px < min_area_px");
  if (!(max_elongation >= 1)) return fail("max_elongation must be >= 1");
  if (!(merged_elongation >= 1)) return fail("merged_elongation must be >= 1");
  if (!(merged_fill > 0 && merged_fill <= 1)) return fail("merged_fill must be in (0, 1]");
  if (saturation_dn < 1 || saturation_dn > 255) return fail("saturation_dn not in [1, 255]");
  if (centroid_margin_px < 0 || centroid_margin_px > 16)
    return fail("centroid_margin_px not in [0, 16]");
  if (max_blobs < 1) return fail("max_blobs must be >= 1");
  if (roi_mask.data != nullptr) {
    std::string w;
    if (!roi_mask.IsValid(&w)) return fail("roi_mask: " + w);
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Row scanning

namespace {

bool CpuHasAvx2Impl() {
#ifdef PTM_X86
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

// Emits the runs of one 64-pixel word `m` starting at column `base`; *open is the start of a run
// continuing from the previous word (-1 if none).
inline void EmitRuns(uint64_t m, int base, int* open, std::vector<int>* runs) {
  int pos = 0;
  while (pos < 64) {
    if (*open < 0) {
      const uint64_t mm = m >> pos;
      if (mm == 0) return;
      pos += __builtin_ctzll(mm);
      *open = base + pos;
    }
    const uint64_t inv = (~m) >> pos;
    if (inv == 0) return;  // the run continues into the next word
    pos += __builtin_ctzll(inv);
    runs->push_back(*open);
    runs->push_back(base + pos);
    *open = -1;
  }
}

inline uint64_t ScalarMask(const uint8_t* row, const uint8_t* mask, int n, uint8_t thr) {
  uint64_t m = 0;
  for (int i = 0; i < n; ++i) {
    const bool b = row[i] >= thr && (mask == nullptr || mask[i] != 0);
    m |= static_cast<uint64_t>(b) << i;
  }
  return m;
}

#ifdef PTM_X86
inline uint64_t Mask64Sse2(const uint8_t* p, const uint8_t* mask, __m128i thr) {
  uint64_t m = 0;
  for (int k = 0; k < 4; ++k) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16 * k));
    __m128i ge = _mm_cmpeq_epi8(_mm_max_epu8(v, thr), v);
    if (mask) {
      const __m128i mv = _mm_loadu_si128(reinterpret_cast<const __m128i*>(mask + 16 * k));
      ge = _mm_andnot_si128(_mm_cmpeq_epi8(mv, _mm_setzero_si128()), ge);
    }
    m |= static_cast<uint64_t>(static_cast<uint32_t>(_mm_movemask_epi8(ge))) << (16 * k);
  }
  return m;
}

void ScanRowSse2(const uint8_t* row, const uint8_t* mask, int width, uint8_t threshold,
                 std::vector<int>* runs) {
  const __m128i thr = _mm_set1_epi8(static_cast<char>(threshold));
  int open = -1;
  int base = 0;
  for (; base + 64 <= width; base += 64) {
    const uint64_t m = Mask64Sse2(row + base, mask ? mask + base : nullptr, thr);
    if (m == 0 && open < 0) continue;
    EmitRuns(m, base, &open, runs);
  }
  if (base < width) {
    const uint64_t m = ScalarMask(row + base, mask ? mask + base : nullptr, width - base, threshold);
    EmitRuns(m, base, &open, runs);
  }
  if (open >= 0) {
    runs->push_back(open);
    runs->push_back(width);
  }
}

__attribute__((target("avx2"))) inline uint64_t Mask64Avx2(const uint8_t* p, const uint8_t* mask,
                                                            __m256i thr) {
  const __m256i v0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  const __m256i v1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32));
  __m256i g0 = _mm256_cmpeq_epi8(_mm256_max_epu8(v0, thr), v0);
  __m256i g1 = _mm256_cmpeq_epi8(_mm256_max_epu8(v1, thr), v1);
  if (mask) {
    const __m256i z = _mm256_setzero_si256();
    const __m256i m0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(mask));
    const __m256i m1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(mask + 32));
    g0 = _mm256_andnot_si256(_mm256_cmpeq_epi8(m0, z), g0);
    g1 = _mm256_andnot_si256(_mm256_cmpeq_epi8(m1, z), g1);
  }
  return static_cast<uint64_t>(static_cast<uint32_t>(_mm256_movemask_epi8(g0))) |
         (static_cast<uint64_t>(static_cast<uint32_t>(_mm256_movemask_epi8(g1))) << 32);
}

__attribute__((target("avx2"))) void ScanRowAvx2(const uint8_t* row, const uint8_t* mask,
                                                 int width, uint8_t threshold,
                                                 std::vector<int>* runs) {
  const __m256i thr = _mm256_set1_epi8(static_cast<char>(threshold));
  int open = -1;
  int base = 0;
  if (mask == nullptr) {
    // Dark-span skip: OR-reduce 256 pixels at a time before building any mask.
    for (; base + 256 <= width; base += 256) {
      if (open < 0) {
        const __m256i* p = reinterpret_cast<const __m256i*>(row + base);
        __m256i mx = _mm256_max_epu8(_mm256_max_epu8(_mm256_loadu_si256(p), _mm256_loadu_si256(p + 1)),
                                     _mm256_max_epu8(_mm256_loadu_si256(p + 2), _mm256_loadu_si256(p + 3)));
        mx = _mm256_max_epu8(mx, _mm256_max_epu8(_mm256_max_epu8(_mm256_loadu_si256(p + 4),
                                                                  _mm256_loadu_si256(p + 5)),
                                                 _mm256_max_epu8(_mm256_loadu_si256(p + 6),
                                                                 _mm256_loadu_si256(p + 7))));
        const __m256i ge = _mm256_cmpeq_epi8(_mm256_max_epu8(mx, thr), mx);
        if (_mm256_movemask_epi8(ge) == 0) continue;
      }
      for (int k = 0; k < 4; ++k) {
        const uint64_t m = Mask64Avx2(row + base + 64 * k, nullptr, thr);
        if (m == 0 && open < 0) continue;
        EmitRuns(m, base + 64 * k, &open, runs);
      }
    }
  }
  for (; base + 64 <= width; base += 64) {
    const uint64_t m = Mask64Avx2(row + base, mask ? mask + base : nullptr, thr);
    if (m == 0 && open < 0) continue;
    EmitRuns(m, base, &open, runs);
  }
  if (base < width) {
    const uint64_t m = ScalarMask(row + base, mask ? mask + base : nullptr, width - base, threshold);
    EmitRuns(m, base, &open, runs);
  }
  if (open >= 0) {
    runs->push_back(open);
    runs->push_back(width);
  }
}
#endif

void ScanRowScalar(const uint8_t* row, const uint8_t* mask, int width, uint8_t threshold,
                   std::vector<int>* runs) {
  int open = -1;
  for (int base = 0; base < width; base += 64) {
    const int n = std::min(64, width - base);
    const uint64_t m = ScalarMask(row + base, mask ? mask + base : nullptr, n, threshold);
    EmitRuns(m, base, &open, runs);
  }
  if (open >= 0) {
    runs->push_back(open);
    runs->push_back(width);
  }
}

// Whole-image scans: one dispatch per frame, runs of all rows appended as [x0, x1) pairs,
// row_start[y] = index (in pairs) of row y's first run.
template <typename RowFn>
inline void ScanImageWith(RowFn fn, const ImageView& img, const ImageView& roi, uint8_t thr,
                          std::vector<int>* pairs, std::vector<int>* row_start) {
  for (int y = 0; y < img.height; ++y) {
    (*row_start)[y] = static_cast<int>(pairs->size() / 2);
    fn(img.Row(y), roi.data ? roi.Row(y) : nullptr, img.width, thr, pairs);
  }
  (*row_start)[img.height] = static_cast<int>(pairs->size() / 2);
}

#ifdef PTM_X86
__attribute__((target("avx2"))) void ScanImageAvx2(const ImageView& img, const ImageView& roi,
                                                   uint8_t thr, std::vector<int>* pairs,
                                                   std::vector<int>* row_start) {
  ScanImageWith(ScanRowAvx2, img, roi, thr, pairs, row_start);
}
void ScanImageSse2(const ImageView& img, const ImageView& roi, uint8_t thr,
                   std::vector<int>* pairs, std::vector<int>* row_start) {
  ScanImageWith(ScanRowSse2, img, roi, thr, pairs, row_start);
}
#endif

void ScanImage(const ImageView& img, const ImageView& roi, uint8_t thr, std::vector<int>* pairs,
               std::vector<int>* row_start) {
  pairs->clear();
  row_start->resize(img.height + 1);
#ifdef PTM_X86
  if (CpuHasAvx2Impl()) {
    ScanImageAvx2(img, roi, thr, pairs, row_start);
  } else {
    ScanImageSse2(img, roi, thr, pairs, row_start);
  }
#else
  ScanImageWith(ScanRowScalar, img, roi, thr, pairs, row_start);
#endif
}

}  // namespace

bool CpuHasAvx2() { return CpuHasAvx2Impl(); }

void ScanRowRuns(const uint8_t* row, const uint8_t* mask_row, int width, uint8_t threshold,
                 std::vector<int>* runs, int use_avx2) {
#ifdef PTM_X86
  const bool avx2 = use_avx2 < 0 ? CpuHasAvx2() : (use_avx2 > 0 && CpuHasAvx2());
  if (use_avx2 == 2) {  // 2: scalar reference (tests)
    ScanRowScalar(row, mask_row, width, threshold, runs);
  } else if (avx2) {
    ScanRowAvx2(row, mask_row, width, threshold, runs);
  } else {
    ScanRowSse2(row, mask_row, width, threshold, runs);
  }
#else
  ScanRowScalar(row, mask_row, width, threshold, runs);
#endif
}

// ---------------------------------------------------------------------------------------------
// Background

void EstimateBackground(const ImageView& image, int row_step, int col_step, double* level_dn,
                        double* noise_dn) {
  // Four interleaved sub-histograms: dark pixels fall in a handful of bins, and increments of
  // one bin back to back would serialise on store-to-load forwarding.
  uint32_t sub[4][256] = {{0}};
  uint32_t n = 0;
  row_step = std::max(1, row_step);
  col_step = std::max(1, col_step);
  for (int y = row_step / 2; y < image.height; y += row_step) {
    const uint8_t* r = image.Row(y);
    int x = (y / row_step) % col_step;
    for (; x + 3 * col_step < image.width; x += 4 * col_step) {
      ++sub[0][r[x]];
      ++sub[1][r[x + col_step]];
      ++sub[2][r[x + 2 * col_step]];
      ++sub[3][r[x + 3 * col_step]];
      n += 4;
    }
    for (; x < image.width; x += col_step) {
      ++sub[0][r[x]];
      ++n;
    }
  }
  uint32_t hist[256];
  for (int v = 0; v < 256; ++v) hist[v] = sub[0][v] + sub[1][v] + sub[2][v] + sub[3][v];
  if (n == 0) {
    *level_dn = 0;
    *noise_dn = 0;
    return;
  }
  // Percentile with the samples of value v spread uniformly over [v - 0.5, v + 0.5).
  auto percentile = [&](double q) {
    const double target = q * n;
    double cum = 0;
    for (int v = 0; v < 256; ++v) {
      if (hist[v] > 0 && cum + hist[v] >= target) {
        return v - 0.5 + (target - cum) / hist[v];
      }
      cum += hist[v];
    }
    return 255.0;
  };
  const double median = percentile(0.5);
  // The upper spread: a background clipped at 0 DN leaves the lower half in bin 0, and the few
  // marker pixels (< 1%) move the 84th percentile by a negligible amount.
  const double p84 = percentile(0.841345);
  *level_dn = std::max(0.0, median);
  *noise_dn = std::max(0.0, p84 - median);
}

// ---------------------------------------------------------------------------------------------
// Extractor

MarkerExtractor::MarkerExtractor(ExtractOptions options) : options_(std::move(options)) {
  std::string why;
  if (!options_.Check(&why)) throw std::invalid_argument(why);
}

void MarkerExtractor::Reset() { have_background_ = false; }

int MarkerExtractor::Find(int i) {
  while (runs_[i].parent != i) {
    runs_[i].parent = runs_[runs_[i].parent].parent;
    i = runs_[i].parent;
  }
  return i;
}

namespace {
// Sum of k^2 for k = 0..n (closed form), as double.
inline double SumSq(double n) { return n * (n + 1) * (2 * n + 1) / 6.0; }

struct Shape {
  double elongation = 1, roundness = 1, fill = 1;
  double cx = 0, cy = 0;
  double ex = 1, ey = 0;  // major axis
};

Shape ShapeOf(const MarkerExtractor::Component& c) {
  Shape s;
  const double n = c.area;
  s.cx = c.sx / n;
  s.cy = c.sy / n;
  // Pixels as unit squares: add 1/12 to each variance so a single pixel is round.
  const double vxx = c.sxx / n - s.cx * s.cx + 1.0 / 12;
  const double vyy = c.syy / n - s.cy * s.cy + 1.0 / 12;
  const double vxy = c.sxy / n - s.cx * s.cy;
  const double tr = vxx + vyy, det = vxx * vyy - vxy * vxy;
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  const double l1 = 0.5 * tr + disc, l2 = std::max(1e-12, 0.5 * tr - disc);
  s.roundness = std::sqrt(l2 / l1);
  s.elongation = 1.0 / s.roundness;
  // A uniform ellipse with these moments has area 4 pi sqrt(l1 l2).
  s.fill = n / (4.0 * M_PI * std::sqrt(l1 * l2));
  // Major-axis eigenvector of [[vxx vxy] [vxy vyy]].
  double ex = vxy, ey = l1 - vxx;
  if (std::abs(vxy) < 1e-12) {
    ex = vxx >= vyy ? 1 : 0;
    ey = vxx >= vyy ? 0 : 1;
  }
  const double en = std::sqrt(ex * ex + ey * ey);
  s.ex = ex / en;
  s.ey = ey / en;
  return s;
}
}  // namespace

// Intensity-weighted, background-subtracted centroid over the blob's grown bounding box. Pixels
// above the threshold that belong to another blob (or lie outside the ROI) are excluded. With a
// dividing line (nx, ny, d), only pixels with side * (nx x + ny y - d) >= 0 count, and the area,
// bounding box and peak of this side's own bright pixels are recomputed.
void MarkerExtractor::Centroid(const ImageView& image, const Component& c, double background,
                               int threshold, const double* line, int side, Blob* blob) const {
  const int m = options_.centroid_margin_px;
  const int x0 = std::max(0, c.x_min - m), x1 = std::min(image.width - 1, c.x_max + m);
  const int y0 = std::max(0, c.y_min - m), y1 = std::min(image.height - 1, c.y_max + m);
  const uint8_t* roi = options_.roi_mask.data;
  if (roi == nullptr && line == nullptr) {
    // Fast path: integer row sums over the whole window (vectorised by the compiler), minus the
    // pixels of other blobs' runs that enter the window (runs of a row are few).
    const int this_comp = comp_of_run_[member_runs_[c.first_member]];
    double sw = 0, swx = 0, swy = 0;
    const int n = x1 - x0 + 1;
    for (int y = y0; y <= y1; ++y) {
      const uint8_t* r = image.Row(y) + x0;
      int64_t s = 0, sx = 0;
#ifdef __SSSE3__
      // Windows up to 16 px wide (markers up to ~14 px): one masked 16-byte load; sum by SAD,
      // index-weighted sum by maddubs (r * i <= 255 * 15, pair sums fit int16). The load must
      // stay inside the buffer: rows but the last are followed by a full row, the last is not.
      const bool load_ok = y + 1 < image.height ? x0 + 16 <= image.stride_bytes + image.width
                                                : x0 + 16 <= image.width;
      if (n <= 16 && load_ok) {
        static const int8_t kIdx[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
        static const uint8_t kMask[32] = {255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
                                          255, 255, 255, 255, 255, 0, 0, 0, 0, 0, 0, 0, 0,
                                          0, 0, 0, 0, 0, 0, 0, 0};
        const __m128i v = _mm_and_si128(
            _mm_loadu_si128(reinterpret_cast<const __m128i*>(r)),
            _mm_loadu_si128(reinterpret_cast<const __m128i*>(kMask + 16 - n)));
        const __m128i sad = _mm_sad_epu8(v, _mm_setzero_si128());
        s = _mm_cvtsi128_si32(sad) + _mm_extract_epi16(sad, 4);
        const __m128i prod = _mm_maddubs_epi16(v, _mm_loadu_si128(reinterpret_cast<const __m128i*>(kIdx)));
        __m128i acc = _mm_madd_epi16(prod, _mm_set1_epi16(1));
        acc = _mm_add_epi32(acc, _mm_shuffle_epi32(acc, _MM_SHUFFLE(1, 0, 3, 2)));
        acc = _mm_add_epi32(acc, _mm_shuffle_epi32(acc, _MM_SHUFFLE(2, 3, 0, 1)));
        sx = _mm_cvtsi128_si32(acc);
      } else
#endif
      // 32-bit sums over chunks of 1024 px (255 * 1024^2 / 2 < 2^31), vectorised.
      for (int c0 = 0; c0 < n; c0 += 1024) {
        const int c1 = std::min(n, c0 + 1024);
        int32_t cs = 0, csx = 0;
        for (int i = c0; i < c1; ++i) {
          cs += r[i];
          csx += r[i] * (i - c0);
        }
        s += cs;
        sx += csx + static_cast<int64_t>(c0) * cs;
      }
      int64_t cnt = n, sum_i = static_cast<int64_t>(n) * (n - 1) / 2;
      for (int k = row_start_[y]; k < row_start_[y + 1]; ++k) {
        if (comp_of_run_[k] == this_comp) continue;
        const int a = std::max(x0, runs_[k].x0), b = std::min(x1 + 1, runs_[k].x1);
        for (int x = a; x < b; ++x) {
          s -= r[x - x0];
          sx -= r[x - x0] * (x - x0);
          --cnt;
          sum_i -= x - x0;
        }
      }
      const double rw = s - background * cnt;
      sw += rw;
      swx += sx - background * sum_i;
      swy += rw * (y - y0);
    }
    if (sw > 0) {
      blob->x = x0 + swx / sw;
      blob->y = y0 + swy / sw;
    } else {
      blob->x = c.sx / c.area;
      blob->y = c.sy / c.area;
    }
    blob->sum_dn = sw;
    return;
  }
  const int* member = member_runs_.data() + c.first_member;
  const int* member_end = member + c.num_members;
  double sw = 0, swx = 0, swy = 0;
  int area = 0, peak = 0, bx0 = x1, by0 = y1, bx1 = x0, by1 = y0;
  bool touches_roi = false;
  for (int y = y0; y <= y1; ++y) {
    const uint8_t* r = image.Row(y);
    const uint8_t* mr = roi ? options_.roi_mask.Row(y) : nullptr;
    while (member < member_end && runs_[*member].y < y) ++member;
    const int* own = member;
    double rw = 0, rwx = 0;
    for (int x = x0; x <= x1; ++x) {
      if (mr && mr[x] == 0) {
        touches_roi = true;
        continue;
      }
      const int v = r[x];
      if (v >= threshold) {
        while (own < member_end && runs_[*own].y == y && runs_[*own].x1 <= x) ++own;
        const bool mine = own < member_end && runs_[*own].y == y && runs_[*own].x0 <= x;
        if (!mine) continue;
      }
      if (line && side * (line[0] * x + line[1] * y - line[2]) < 0) continue;
      const double w = v - background;
      rw += w;
      rwx += w * (x - x0);
      if (line && v >= threshold) {
        ++area;
        peak = std::max(peak, v);
        bx0 = std::min(bx0, x);
        bx1 = std::max(bx1, x);
        by0 = std::min(by0, y);
        by1 = std::max(by1, y);
      }
    }
    sw += rw;
    swx += rwx;
    swy += rw * (y - y0);
  }
  if (sw > 0) {
    blob->x = x0 + swx / sw;
    blob->y = y0 + swy / sw;
  } else {  // no signal above the background: binary centroid
    blob->x = c.sx / c.area;
    blob->y = c.sy / c.area;
  }
  blob->sum_dn = sw;
  if (touches_roi) blob->flags |= kBlobTouchesRoi;
  if (line) {
    blob->area_px = area;
    blob->peak_dn = peak;
    blob->x_min = bx0;
    blob->x_max = bx1;
    blob->y_min = by0;
    blob->y_max = by1;
  }
}

// Splits a merged blob at the deepest valley of its background-subtracted intensity profile along
// the major axis, if the profile has two peaks with a valley below 75% of the lower one.
bool MarkerExtractor::TrySplit(const ImageView& image, const Component& c, double background,
                               int threshold, Blob* a, Blob* b) {
  const Shape s = ShapeOf(c);
  const double half = 0.5 * std::hypot(c.x_max - c.x_min + 1, c.y_max - c.y_min + 1) + 1;
  const int nbins = static_cast<int>(2 * half) + 1;
  profile_.assign(nbins, 0.f);
  const int* member = member_runs_.data() + c.first_member;
  for (int k = 0; k < c.num_members; ++k) {
    const Run& r = runs_[member[k]];
    const uint8_t* row = image.Row(r.y);
    for (int x = r.x0; x < r.x1; ++x) {
      const double t = (x - s.cx) * s.ex + (r.y - s.cy) * s.ey + half;
      const int bin = std::clamp(static_cast<int>(t), 0, nbins - 1);
      profile_[bin] += static_cast<float>(row[x] - background);
    }
  }
  // Light smoothing [1 2 1] / 4.
  std::vector<float> sm(nbins);
  for (int i = 0; i < nbins; ++i) {
    const float l = profile_[std::max(0, i - 1)], r = profile_[std::min(nbins - 1, i + 1)];
    sm[i] = 0.25f * l + 0.5f * profile_[i] + 0.25f * r;
  }
  // Global maximum, then the best second peak with a valley between them.
  int p1 = static_cast<int>(std::max_element(sm.begin(), sm.end()) - sm.begin());
  int best_valley = -1;
  float best_score = 0;
  for (int p2 = 0; p2 < nbins; ++p2) {
    if (std::abs(p2 - p1) < 2) continue;
    const bool is_peak = (p2 == 0 || sm[p2] >= sm[p2 - 1]) && (p2 == nbins - 1 || sm[p2] >= sm[p2 + 1]);
    if (!is_peak || sm[p2] <= 0) continue;
    const int lo = std::min(p1, p2), hi = std::max(p1, p2);
    int v = lo + 1;
    for (int i = lo + 1; i < hi; ++i)
      if (sm[i] < sm[v]) v = i;
    const float lower = std::min(sm[p1], sm[p2]);
    if (sm[v] < 0.75f * lower && lower - sm[v] > best_score) {
      best_score = lower - sm[v];
      best_valley = v;
    }
  }
  if (best_valley < 0) return false;
  // Dividing line through the valley centre (bin centre), perpendicular to the major axis.
  const double tv = best_valley + 0.5 - half;
  const double line[3] = {s.ex, s.ey, s.ex * s.cx + s.ey * s.cy + tv};
  *a = Blob{};
  *b = Blob{};
  Centroid(image, c, background, threshold, line, +1, a);
  Centroid(image, c, background, threshold, line, -1, b);
  if (a->area_px == 0 || b->area_px == 0) return false;
  return true;
}

ExtractSummary MarkerExtractor::Extract(const ImageView& image, std::vector<Blob>* blobs) {
  ExtractSummary sum;
  blobs->clear();
  std::string why;
  if (!image.IsValid(&why)) {
    sum.message = why;
    return sum;
  }
  const ImageView& roi = options_.roi_mask;
  if (roi.data && (roi.width != image.width || roi.height != image.height)) {
    sum.message = "roi_mask is " + std::to_string(roi.width) + "x" + std::to_string(roi.height) +
                  " but the image is " + std::to_string(image.width) + "x" +
                  std::to_string(image.height);
    return sum;
  }

  // 1. Threshold and background.
  int threshold = options_.threshold_dn;
  double background = options_.background_dn;
  if (options_.threshold_mode == ExtractOptions::ThresholdMode::kAdaptive ||
      options_.background_dn < 0) {
    double level, noise;
    EstimateBackground(image, options_.background_row_step, options_.background_col_step, &level,
                       &noise);
    if (!have_background_) {
      background_dn_ = level;
      noise_dn_ = noise;
      have_background_ = true;
    } else {
      const double a = options_.background_smoothing;
      background_dn_ = (1 - a) * background_dn_ + a * level;
      noise_dn_ = (1 - a) * noise_dn_ + a * noise;
    }
    if (options_.background_dn < 0 ||
        options_.threshold_mode == ExtractOptions::ThresholdMode::kAdaptive)
      background = background_dn_;
    sum.noise_dn = noise_dn_;
    if (options_.threshold_mode == ExtractOptions::ThresholdMode::kAdaptive) {
      const double contrast =
          std::max(options_.threshold_k_sigma * noise_dn_, options_.min_contrast_dn);
      threshold = static_cast<int>(std::ceil(background_dn_ + contrast));
      threshold = std::clamp(threshold, 1, 255);
    }
  }
  sum.threshold_dn = threshold;
  sum.background_dn = background;

  // 2-3. Runs and union-find labelling.
  ScanImage(image, roi, static_cast<uint8_t>(threshold), &scan_, &row_start_);
  const int total_runs = static_cast<int>(scan_.size() / 2);
  runs_.resize(total_runs);
  for (int y = 0; y < image.height; ++y) {
    const int cur_begin = row_start_[y], cur_end = row_start_[y + 1];
    if (cur_begin == cur_end) continue;
    for (int i = cur_begin; i < cur_end; ++i) runs_[i] = Run{y, scan_[2 * i], scan_[2 * i + 1], i};
    if (y == 0) continue;
    const int prev_begin = row_start_[y - 1], prev_end = cur_begin;
    if (prev_begin == prev_end) continue;
    int j = prev_begin;
    for (int i = cur_begin; i < cur_end; ++i) {
      // 8-connectivity: prev [a, b) touches cur [c, d) iff a <= d and b >= c.
      while (j < prev_end && runs_[j].x1 < runs_[i].x0) ++j;
      for (int k = j; k < prev_end && runs_[k].x0 <= runs_[i].x1; ++k) {
        const int ri = Find(i), rk = Find(k);
        if (ri != rk) {
          if (ri < rk) runs_[rk].parent = ri;
          else runs_[ri].parent = rk;
        }
      }
    }
  }
  const int num_runs = static_cast<int>(runs_.size());
  sum.num_runs = num_runs;

  // Components in raster order of their first run, with closed-form binary moments.
  root_to_component_.assign(num_runs, -1);
  components_.clear();
  std::vector<int>& comp_of_run = comp_of_run_;
  comp_of_run.resize(num_runs);
  for (int i = 0; i < num_runs; ++i) {
    const int root = Find(i);
    int ci = root_to_component_[root];
    if (ci < 0) {
      ci = static_cast<int>(components_.size());
      root_to_component_[root] = ci;
      Component c;
      c.x_min = runs_[i].x0;
      c.x_max = runs_[i].x1 - 1;
      c.y_min = c.y_max = runs_[i].y;
      components_.push_back(c);
    }
    comp_of_run[i] = ci;
    Component& c = components_[ci];
    const Run& r = runs_[i];
    const int n = r.x1 - r.x0;
    const double y = r.y;
    const double sx = 0.5 * n * (r.x0 + r.x1 - 1);
    c.area += n;
    c.sx += sx;
    c.sy += n * y;
    c.sxx += SumSq(r.x1 - 1) - SumSq(r.x0 - 1);
    c.syy += n * y * y;
    c.sxy += sx * y;
    c.x_min = std::min(c.x_min, r.x0);
    c.x_max = std::max(c.x_max, r.x1 - 1);
    c.y_max = r.y;
    const uint8_t* row = image.Row(r.y);
    int pk = c.peak;
    for (int x = r.x0; x < r.x1; ++x) pk = std::max(pk, static_cast<int>(row[x]));
    c.peak = pk;
  }
  const int num_comp = static_cast<int>(components_.size());
  sum.num_components = num_comp;
  // Member runs grouped by component (counting sort keeps raster order within a component).
  for (auto& c : components_) c.num_members = 0;
  for (int i = 0; i < num_runs; ++i) ++components_[comp_of_run[i]].num_members;
  int acc = 0;
  for (auto& c : components_) {
    c.first_member = acc;
    acc += c.num_members;
    c.num_members = 0;
  }
  member_runs_.resize(num_runs);
  for (int i = 0; i < num_runs; ++i) {
    Component& c = components_[comp_of_run[i]];
    member_runs_[c.first_member + c.num_members++] = i;
  }

  // 4-5. Filters, centroids, merged markers.
  const int W = image.width, H = image.height;
  auto finish = [&](const Component& c, Blob* b) {
    if (b->x_min == 0 || b->y_min == 0 || b->x_max == W - 1 || b->y_max == H - 1)
      b->flags |= kBlobTouchesBorder;
    if (b->peak_dn >= options_.saturation_dn) b->flags |= kBlobSaturated;
  };
  auto push = [&](const Blob& b) {
    if (static_cast<int>(blobs->size()) >= options_.max_blobs) {
      sum.truncated = true;
      return;
    }
    blobs->push_back(b);
  };
  for (const Component& c : components_) {
    if (c.area < options_.min_area_px || c.area > options_.max_area_px) {
      ++sum.num_rejected_area;
      continue;
    }
    const Shape s = ShapeOf(c);
    Blob blob;
    blob.area_px = c.area;
    blob.x_min = c.x_min;
    blob.y_min = c.y_min;
    blob.x_max = c.x_max;
    blob.y_max = c.y_max;
    blob.peak_dn = c.peak;
    blob.roundness = s.roundness;
    blob.elongation = s.elongation;
    const bool merged = c.area >= options_.merged_min_area_px &&
                        (s.elongation > options_.merged_elongation || s.fill < options_.merged_fill);
    if (merged) {
      ++sum.num_merged;
      blob.flags |= kBlobMerged;
      Blob a, b;
      if (options_.split_merged && TrySplit(image, c, background, threshold, &a, &b)) {
        ++sum.num_split;
        for (Blob* h : {&a, &b}) {
          h->flags |= kBlobMerged | kBlobSplit;
          // Shape of a half: from its bounding box only (cheap, and enough for the filter).
          const double w = h->x_max - h->x_min + 1, hh = h->y_max - h->y_min + 1;
          h->elongation = std::max(w, hh) / std::min(w, hh);
          h->roundness = 1.0 / h->elongation;
          finish(c, h);
          if (h->area_px < options_.min_area_px) {
            ++sum.num_rejected_area;
            continue;
          }
          push(*h);
        }
        continue;
      }
    }
    if (s.elongation > options_.max_elongation) {
      ++sum.num_rejected_elongation;
      continue;
    }
    Centroid(image, c, background, threshold, nullptr, 0, &blob);
    finish(c, &blob);
    push(blob);
  }
  sum.ok = true;
  return sum;
}

std::vector<Blob> ExtractBlobs(const ImageView& image, const ExtractOptions& options,
                               ExtractSummary* summary) {
  MarkerExtractor ex(options);
  std::vector<Blob> blobs;
  ExtractSummary s = ex.Extract(image, &blobs);
  if (summary) *summary = s;
  return blobs;
}

}  // namespace ptm
