// Bindings of ptm/extract: ExtractOptions, MarkerExtractor, EstimateBackground. Images are 2-D
// uint8 numpy arrays with unit column stride (any row stride, e.g. a crop of a larger frame).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>

#include "common.h"
#include "options.h"
#include "ptm/extract/extract.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

using U8Array = py::array_t<uint8_t, py::array::forcecast>;

ImageView ViewOf(const py::array& a, const char* what) {
  if (a.ndim() != 2) {
    throw std::invalid_argument(std::string(what) + " must be a 2-D uint8 array, got ndim " +
                                std::to_string(a.ndim()));
  }
  if (a.dtype().kind() != 'u' || a.itemsize() != 1) {
    throw std::invalid_argument(std::string(what) + " must have dtype uint8, got " +
                                std::string(py::str(a.dtype())));
  }
  if (a.strides(1) != 1 || a.strides(0) < a.shape(1)) {
    throw std::invalid_argument(std::string(what) +
                                " must have contiguous rows (column stride 1); use "
                                "numpy.ascontiguousarray");
  }
  return ImageView{static_cast<const uint8_t*>(a.data()), static_cast<int>(a.shape(1)),
                   static_cast<int>(a.shape(0)), static_cast<std::ptrdiff_t>(a.strides(0))};
}

// Keeps the ROI mask array alive as long as the extractor that points into it.
struct PyExtractor {
  py::object mask;
  std::unique_ptr<MarkerExtractor> extractor;
};

py::dict SummaryDict(const ExtractSummary& s) {
  py::dict d;
  d["ok"] = s.ok;
  d["message"] = s.message;
  d["threshold_dn"] = s.threshold_dn;
  d["background_dn"] = s.background_dn;
  d["noise_dn"] = s.noise_dn;
  d["num_runs"] = s.num_runs;
  d["num_components"] = s.num_components;
  d["num_rejected_area"] = s.num_rejected_area;
  d["num_rejected_elongation"] = s.num_rejected_elongation;
  d["num_merged"] = s.num_merged;
  d["num_split"] = s.num_split;
  d["truncated"] = s.truncated;
  return d;
}

py::dict BlobArrays(const std::vector<Blob>& blobs) {
  const py::ssize_t n = static_cast<py::ssize_t>(blobs.size());
  py::array_t<double> xy({n, py::ssize_t(2)});
  py::array_t<int32_t> area(n), peak(n), bbox({n, py::ssize_t(4)});
  py::array_t<double> sum(n), roundness(n), elongation(n);
  py::array_t<uint32_t> flags(n);
  auto mxy = xy.mutable_unchecked<2>();
  auto mbb = bbox.mutable_unchecked<2>();
  auto ma = area.mutable_unchecked<1>(), mp = peak.mutable_unchecked<1>();
  auto ms = sum.mutable_unchecked<1>(), mr = roundness.mutable_unchecked<1>(),
       me = elongation.mutable_unchecked<1>();
  auto mf = flags.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const Blob& b = blobs[i];
    mxy(i, 0) = b.x;
    mxy(i, 1) = b.y;
    mbb(i, 0) = b.x_min;
    mbb(i, 1) = b.y_min;
    mbb(i, 2) = b.x_max;
    mbb(i, 3) = b.y_max;
    ma(i) = b.area_px;
    mp(i) = b.peak_dn;
    ms(i) = b.sum_dn;
    mr(i) = b.roundness;
    me(i) = b.elongation;
    mf(i) = b.flags;
  }
  py::dict d;
  d["xy"] = xy;
  d["area_px"] = area;
  d["bbox"] = bbox;
  d["peak_dn"] = peak;
  d["sum_dn"] = sum;
  d["roundness"] = roundness;
  d["elongation"] = elongation;
  d["flags"] = flags;
  return d;
}

}  // namespace

void BindExtract(py::module_& m) {
  py::enum_<ExtractOptions::ThresholdMode>(m, "ThresholdMode")
      .value("FIXED", ExtractOptions::ThresholdMode::kFixed)
      .value("ADAPTIVE", ExtractOptions::ThresholdMode::kAdaptive);

  using Mode = ExtractOptions::ThresholdMode;
  BindOptions<ExtractOptions>(m, "ExtractOptions", "Marker extraction: threshold, blob filters, centroids",
                              CheckWhy<ExtractOptions>)
      .field("threshold_mode", &ExtractOptions::threshold_mode, "how the threshold is chosen",
             {{"fixed", Mode::kFixed}, {"adaptive", Mode::kAdaptive}})
      .field("threshold_dn", &ExtractOptions::threshold_dn, "fixed mode: pixels >= this are bright, DN (1..255)")
      .field("background_dn", &ExtractOptions::background_dn,
             "fixed mode: background subtracted in the centroid, DN; < 0 = estimated per frame")
      .field("threshold_k_sigma", &ExtractOptions::threshold_k_sigma,
             "adaptive mode: threshold = background + max(k_sigma * noise, min_contrast_dn)")
      .field("min_contrast_dn", &ExtractOptions::min_contrast_dn, "adaptive mode: least threshold - background, DN")
      .field("background_smoothing", &ExtractOptions::background_smoothing,
             "adaptive mode: weight of the new frame in the running background (1 = this frame)")
      .field("threshold_from_previous_frame", &ExtractOptions::threshold_from_previous_frame,
             "adaptive mode: threshold from the frames before (one pass over the image)")
      .field("background_row_step", &ExtractOptions::background_row_step, "background histogram row step, px")
      .field("background_col_step", &ExtractOptions::background_col_step, "background histogram column step, px")
      .field("min_area_px", &ExtractOptions::min_area_px, "blobs with fewer bright pixels are dropped")
      .field("max_area_px", &ExtractOptions::max_area_px, "blobs with more bright pixels are dropped")
      .field("max_elongation", &ExtractOptions::max_elongation,
             "blobs (after any split) more elongated than this are dropped")
      .field("merged_elongation", &ExtractOptions::merged_elongation,
             "blobs of >= merged_min_area_px more elongated than this are flagged merged")
      .field("merged_min_area_px", &ExtractOptions::merged_min_area_px, "least area of a merged blob, px")
      .field("merged_fill", &ExtractOptions::merged_fill,
             "blobs filling less than this share of their moment ellipse are flagged merged")
      .field("split_merged", &ExtractOptions::split_merged, "split merged blobs with two peaks at the valley")
      .field("saturation_dn", &ExtractOptions::saturation_dn, "pixels at or above this are saturated, DN")
      .field("centroid_margin_px", &ExtractOptions::centroid_margin_px,
             "the centroid window is the bounding box grown by this, px")
      .field("max_blobs", &ExtractOptions::max_blobs, "at most this many blobs per frame (first in raster order)");

  m.attr("BLOB_TOUCHES_BORDER") = static_cast<uint32_t>(kBlobTouchesBorder);
  m.attr("BLOB_SATURATED") = static_cast<uint32_t>(kBlobSaturated);
  m.attr("BLOB_MERGED") = static_cast<uint32_t>(kBlobMerged);
  m.attr("BLOB_SPLIT") = static_cast<uint32_t>(kBlobSplit);
  m.attr("BLOB_TOUCHES_ROI") = static_cast<uint32_t>(kBlobTouchesRoi);

  py::class_<PyExtractor>(m, "MarkerExtractor")
      .def(py::init([](const ExtractOptions& options, py::object roi_mask) {
             auto p = std::make_unique<PyExtractor>();
             ExtractOptions o = options;
             if (!roi_mask.is_none()) {
               py::array a = U8Array::ensure(roi_mask);
               if (!a) throw std::invalid_argument("roi_mask must be convertible to uint8");
               a = py::array::ensure(a, py::array::c_style);
               o.roi_mask = ViewOf(a, "roi_mask");
               p->mask = a;
             }
             p->extractor = std::make_unique<MarkerExtractor>(o);
             return p;
           }),
           py::arg("options") = ExtractOptions{}, py::arg("roi_mask") = py::none())
      .def("reset", [](PyExtractor& p) { p.extractor->Reset(); })
      .def(
          "extract",
          [](PyExtractor& p, const py::array& image) {
            const ImageView v = ViewOf(image, "image");
            std::vector<Blob> blobs;
            ExtractSummary s;
            {
              py::gil_scoped_release release;
              s = p.extractor->Extract(v, &blobs);
            }
            return py::make_tuple(BlobArrays(blobs), SummaryDict(s));
          },
          py::arg("image"),
          "(H, W) uint8 image -> (dict of blob arrays, summary dict). Rows may be strided.");

  m.def(
      "estimate_background",
      [](const py::array& image, int row_step, int col_step) {
        double level, noise;
        EstimateBackground(ViewOf(image, "image"), row_step, col_step, &level, &noise);
        return py::make_tuple(level, noise);
      },
      py::arg("image"), py::arg("row_step") = 16, py::arg("col_step") = 8,
      "Background level and noise sigma (DN) of an image from a sparse histogram.");
}

}  // namespace ptm::bindings
