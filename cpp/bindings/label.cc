// Bindings of ptm::label: type conversion only. Python-facing API: ptmocap.label.
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "common.h"
#include "options.h"
#include "ptm/label/labeler.h"
#include "ptm/label/scene.h"
#include "ptm/label/scenes.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

using label::BodyModel;
using label::LabelResult;

py::array_t<double> ToArray(const std::vector<Eigen::Vector3d>& v) {
  py::array_t<double> out({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto a = out.mutable_unchecked<2>();
  for (size_t k = 0; k < v.size(); ++k)
    for (int d = 0; d < 3; ++d) a(k, d) = v[k](d);
  return out;
}

std::vector<Eigen::Vector3d> FromArray(const py::array_t<double, py::array::c_style | py::array::forcecast>& a,
                                       const char* what) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw std::invalid_argument(std::string(what) + " must have shape (n, 3)");
  std::vector<Eigen::Vector3d> v(a.shape(0));
  auto r = a.unchecked<2>();
  for (py::ssize_t k = 0; k < a.shape(0); ++k) v[k] = Eigen::Vector3d(r(k, 0), r(k, 1), r(k, 2));
  return v;
}

py::array_t<int32_t> ToIntArray(const std::vector<int>& v) {
  py::array_t<int32_t> out(std::vector<py::ssize_t>{static_cast<py::ssize_t>(v.size())});
  auto a = out.mutable_unchecked<1>();
  for (size_t k = 0; k < v.size(); ++k) a(k) = v[k];
  return out;
}

py::tuple SceneTuple(const label::Scene& s) {
  py::array_t<double> xyz({static_cast<py::ssize_t>(s.num_points()), py::ssize_t{3}});
  std::copy(s.xyz.begin(), s.xyz.end(), xyz.mutable_data());
  return py::make_tuple(xyz, ToIntArray(s.truth));
}

}  // namespace

void BindLabel(py::module_& m) {
  py::class_<label::PartModel>(m, "PartModel")
      .def(py::init<>())
      .def_readwrite("name", &label::PartModel::name)
      .def_readwrite("markers", &label::PartModel::markers)
      .def_property(
          "local_mm", [](const label::PartModel& p) { return ToArray(p.local_mm); },
          [](label::PartModel& p, const py::array_t<double, py::array::c_style | py::array::forcecast>& a) {
            p.local_mm = FromArray(a, "local_mm");
          })
      .def_readwrite("tolerance_mm", &label::PartModel::tolerance_mm)
      .def_readwrite("marker_tolerance_mm", &label::PartModel::marker_tolerance_mm)
      .def_readwrite("marker_sigma_mm", &label::PartModel::marker_sigma_mm)
      .def_readwrite("marker_seen", &label::PartModel::marker_seen)
      .def_readwrite("up_local", &label::PartModel::up_local)
      .def_readwrite("up_kappa", &label::PartModel::up_kappa);
  py::class_<label::LinkBand>(m, "LinkBand")
      .def(py::init<>())
      .def(py::init([](int a, int b, double lo, double hi) { return label::LinkBand{a, b, lo, hi}; }))
      .def_readwrite("marker_a", &label::LinkBand::marker_a)
      .def_readwrite("marker_b", &label::LinkBand::marker_b)
      .def_readwrite("min_mm", &label::LinkBand::min_mm)
      .def_readwrite("max_mm", &label::LinkBand::max_mm);
  py::class_<label::LinkJoint>(m, "LinkJoint")
      .def(py::init<>())
      .def(py::init([](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol, double sigma) {
             return label::LinkJoint{a, b, tol, sigma};
           }),
           py::arg("local_a"), py::arg("local_b"), py::arg("tolerance_mm"), py::arg("sigma_mm") = 0.0)
      .def_readwrite("local_a", &label::LinkJoint::local_a)
      .def_readwrite("local_b", &label::LinkJoint::local_b)
      .def_readwrite("tolerance_mm", &label::LinkJoint::tolerance_mm)
      .def_readwrite("sigma_mm", &label::LinkJoint::sigma_mm);
  py::class_<label::LinkModel>(m, "LinkModel")
      .def(py::init<>())
      .def_readwrite("part_a", &label::LinkModel::part_a)
      .def_readwrite("part_b", &label::LinkModel::part_b)
      .def_readwrite("bands", &label::LinkModel::bands)
      .def_readwrite("joints", &label::LinkModel::joints)
      .def_readwrite("rel_rotation", &label::LinkModel::rel_rotation)
      .def_readwrite("rel_kappa", &label::LinkModel::rel_kappa);
  py::class_<label::ExtraBand>(m, "ExtraBand")
      .def(py::init<>())
      .def(py::init([](int part, int marker, double lo, double hi) { return label::ExtraBand{part, marker, lo, hi}; }))
      .def_readwrite("part", &label::ExtraBand::part)
      .def_readwrite("marker", &label::ExtraBand::marker)
      .def_readwrite("min_mm", &label::ExtraBand::min_mm)
      .def_readwrite("max_mm", &label::ExtraBand::max_mm);
  py::class_<label::ExtraModel>(m, "ExtraModel")
      .def(py::init<>())
      .def_readwrite("marker", &label::ExtraModel::marker)
      .def_readwrite("bands", &label::ExtraModel::bands);
  py::class_<BodyModel>(m, "BodyModelData")
      .def(py::init<>())
      .def_readwrite("marker_names", &BodyModel::marker_names)
      .def_readwrite("parts", &BodyModel::parts)
      .def_readwrite("links", &BodyModel::links)
      .def_readwrite("extras", &BodyModel::extras)
      .def_readwrite("up", &BodyModel::up)
      .def("check", &BodyModel::Check)
      .def("is_valid", [](const BodyModel& b) {
        std::string why;
        const bool ok = b.IsValid(&why);
        return py::make_tuple(ok, why);
      });

  m.def(
      "pose_log_prior",
      [](const label::PartModel& part, const Eigen::Matrix3d& world_from_part_R, const Eigen::Vector3d& up) {
        return label::PoseLogPrior(part, world_from_part_R, up);
      },
      py::arg("part"), py::arg("world_from_part_R"), py::arg("up"),
      "Log prior (nats vs a uniform orientation) of a part's rotation from its vertical prior.");
  m.def(
      "relative_rotation_log_prior",
      [](const label::LinkModel& link, const Eigen::Matrix3d& ra, const Eigen::Matrix3d& rb) {
        return label::RelativeRotationLogPrior(link, ra, rb);
      },
      py::arg("link"), py::arg("ra"), py::arg("rb"),
      "Log prior (nats vs the Haar measure) of two linked parts' rotations ra, rb (world_from_part).");

  py::enum_<label::Method>(m, "LabelMethod")
      .value("FAST", label::Method::kFast)
      .value("REFERENCE", label::Method::kReference);
  BindOptions<label::LabelerOptions>(m, "LabelerOptions", "Labeler: polyhedra search, temporal prior, decisions",
                                     CheckWhy<label::LabelerOptions>)
      .field("num_threads", &label::LabelerOptions::num_threads,
             "pool size including the calling thread; <= 0: hardware concurrency")
      .field("parallel_min_us", &label::LabelerOptions::parallel_min_us,
             "part searches go to the pool only while recent frames take this long, us (0: always)")
      .field("pool_spin_us", &label::LabelerOptions::pool_spin_us,
             "pool workers spin this long after a parallel loop before sleeping, us")
      .field("method", &label::LabelerOptions::method, "search algorithm",
             {{"fast", label::Method::kFast}, {"reference", label::Method::kReference}})
      .field("max_triangles", &label::LabelerOptions::max_triangles,
             "triangles ranked per part (most distinctive first); 0 = all")
      .field("max_candidates", &label::LabelerOptions::max_candidates,
             "candidates kept per part and frame")
      .field("min_found", &label::LabelerOptions::min_found,
             "observed vertices a part candidate needs (>= 3)")
      .field("confirm_factor", &label::LabelerOptions::confirm_factor,
             "eq. 1 confirmation radius, in part tolerances")
      .field("all_triangles", &label::LabelerOptions::all_triangles,
             "search every ranked triangle even when a part was found complete")
      .field("share_searches", &label::LabelerOptions::share_searches,
             "fast method: parts with identical rigid models are searched once")
      .field("max_nodes", &label::LabelerOptions::max_nodes,
             "work budget per frame in search nodes; 0: the method's default")
      .field("use_prior", &label::LabelerOptions::use_prior,
             "LabelBatch: the previous frame's result is a temporal prior")
      .field("track_radius_mm", &label::LabelerOptions::track_radius_mm,
             "temporal prior: vertices are looked up within this radius of the previous pose, mm")
      .field("track_tolerance_factor", &label::LabelerOptions::track_tolerance_factor,
             "temporal prior: re-confirmation tolerances, in search tolerances")
      .field("predict_motion", &label::LabelerOptions::predict_motion,
             "temporal prior: look for a part where its motion carries it (constant velocity)")
      .field("track_coast_frames", &label::LabelerOptions::track_coast_frames,
             "temporal prior: a part lost this many frames is still looked for near its prediction")
      .field("prior_chunk", &label::LabelerOptions::prior_chunk,
             "LabelBatch with use_prior: the prior restarts every this many frames")
      .field("bidirectional", &label::LabelerOptions::bidirectional,
             "LabelBatch with use_prior: label each chunk forward and backward and merge (offline)")
      .field("extra_min_bands", &label::LabelerOptions::extra_min_bands,
             "extras need this many of their bands checkable")
      .field("ambiguity_margin", &label::LabelerOptions::ambiguity_margin,
             "a rival within this margin (rms / tolerance) leaves a part unlabeled; < 0: off")
      .field("isolated_min_found", &label::LabelerOptions::isolated_min_found,
             "an isolated part stays unlabeled unless it has this many observed markers")
      .field("isolated_max_rms", &label::LabelerOptions::isolated_max_rms,
             "a lone triangle stays unlabeled unless its rms is at most this share of the tolerance")
      .field("isolated_max_rms_mm", &label::LabelerOptions::isolated_max_rms_mm,
             "... and at most this many mm")
      .field("isolated_supported_max_rms_mm", &label::LabelerOptions::isolated_supported_max_rms_mm,
             "... or this many mm with a partly seen neighbour")
      .field("partial_neighbours", &label::LabelerOptions::partial_neighbours,
             "an isolated part with a partly seen neighbour wins ties with rivals without one")
      .field("partial_at_joints", &label::LabelerOptions::partial_at_joints,
             "the partial evidence must also lie where the link's joints put its markers")
      .field("chain_evidence", &label::LabelerOptions::chain_evidence,
             "a neighbour with one marker jointed to a found part supports an isolated part")
      .field("continuity", &label::LabelerOptions::continuity,
             "temporal prior: an ambiguous part takes a recent frame's unambiguous mapping")
      .field("continuity_anchored", &label::LabelerOptions::continuity_anchored,
             "... only from a corroborated label")
      .field("continuity_coast_frames", &label::LabelerOptions::continuity_coast_frames,
             "frames continuity remembers a part's last unambiguous labels")
      .field("continuity_across_parts", &label::LabelerOptions::continuity_across_parts,
             "continuity may hand ambiguous points to the part a recent frame gave them to")
      .field("widen_factor", &label::LabelerOptions::widen_factor,
             "a linked part left out is searched again with tolerances times this (1: never)")
      .field("adapt_frames", &label::LabelerOptions::adapt_frames,
             "online adaptation of link bands and joints, forgetting over this many frames (0: off)")
      .field("adapt_part_factor", &label::LabelerOptions::adapt_part_factor,
             "... and of the parts' own tolerances up to this many times the fit's (1: fixed)")
      .field("pose_prior_weight", &label::LabelerOptions::pose_prior_weight,
             "weight of the fitted pose priors in the candidate score, per nat (0: ignored)");

  py::class_<label::PartResult>(m, "PartResult")
      .def_readonly("found", &label::PartResult::found)
      .def_readonly("num_found", &label::PartResult::num_found)
      .def_readonly("rms_mm", &label::PartResult::rms_mm)
      .def_property_readonly("rotation", [](const label::PartResult& p) { return p.world_from_part.rotation; })
      .def_property_readonly("translation", [](const label::PartResult& p) { return p.world_from_part.translation; })
      .def_readonly("num_candidates", &label::PartResult::num_candidates)
      .def_readonly("triangle_hits", &label::PartResult::triangle_hits)
      .def_readonly("tracked", &label::PartResult::tracked)
      .def_readonly("num_ambiguous", &label::PartResult::num_ambiguous)
      .def_readonly("isolated", &label::PartResult::isolated)
      .def_readonly("widened", &label::PartResult::widened)
      .def_readonly("partly_seen_neighbour", &label::PartResult::partly_seen_neighbour)
      .def_readonly("continued", &label::PartResult::continued)
      .def_readonly("has_motion", &label::PartResult::has_motion)
      .def_property_readonly("motion_rotation", [](const label::PartResult& p) { return p.motion.rotation; })
      .def_property_readonly("motion_translation", [](const label::PartResult& p) { return p.motion.translation; })
      .def_readonly("trackable", &label::PartResult::trackable)
      .def_readonly("frames_lost", &label::PartResult::frames_lost)
      .def_property_readonly("predicted_rotation", [](const label::PartResult& p) { return p.predicted.rotation; })
      .def_property_readonly("predicted_translation", [](const label::PartResult& p) { return p.predicted.translation; });
  py::class_<LabelResult>(m, "LabelResult")
      .def_property_readonly("assignment", [](const LabelResult& r) { return ToIntArray(r.assignment); })
      .def_property_readonly("estimated_markers", [](const LabelResult& r) { return ToIntArray(r.estimated_markers); })
      .def_property_readonly("estimated_positions", [](const LabelResult& r) { return ToArray(r.estimated_positions); })
      .def_readonly("parts", &LabelResult::parts)
      .def_readonly("nodes", &LabelResult::nodes)
      .def_readonly("search_complete", &LabelResult::search_complete)
      .def_readonly("used_prior", &LabelResult::used_prior)
      .def_readonly("parallel_parts", &LabelResult::parallel_parts)
      .def_readonly("time_us", &LabelResult::time_us);

  py::class_<label::Labeler>(m, "Labeler")
      .def(py::init<BodyModel, label::LabelerOptions>(), py::arg("model"), py::arg("options"))
      .def_property_readonly("options", &label::Labeler::options)
      .def(
          "label",
          [](label::Labeler& lab, const py::array_t<double, py::array::c_style | py::array::forcecast>& points,
             const LabelResult* prior) {
            if (points.ndim() != 2 || points.shape(1) != 3)
              throw std::invalid_argument("points must have shape (n, 3), got ndim " + std::to_string(points.ndim()));
            const double* data = points.data();
            const int n = static_cast<int>(points.shape(0));
            py::gil_scoped_release release;
            return lab.Label(data, n, prior);
          },
          py::arg("points"), py::arg("prior") = nullptr)
      .def(
          "label_batch",
          [](label::Labeler& lab, const py::array_t<double, py::array::c_style | py::array::forcecast>& frames) {
            if (frames.ndim() != 3 || frames.shape(2) != 3)
              throw std::invalid_argument("frames must have shape (F, N, 3), got ndim " + std::to_string(frames.ndim()));
            const double* data = frames.data();
            const int f = static_cast<int>(frames.shape(0)), n = static_cast<int>(frames.shape(1));
            py::gil_scoped_release release;
            return lab.LabelBatch(data, f, n);
          },
          py::arg("frames"))
      .def("last_candidates", [](const label::Labeler& lab) {
        py::list parts;
        for (const auto& cands : lab.LastCandidates()) {
          py::list l;
          for (const auto& c : cands) l.append(py::make_tuple(c.rows, c.num_found, c.rms_mm, c.score));
          parts.append(l);
        }
        return parts;
      }, "Diagnostics: per part, the candidates (rows, num_found, rms_mm, score) of the last label() call.");

  // Synthetic scenes (tests and benchmarks): (model, points (n, 3), truth (n,) marker or -1).
  m.def(
      "make_table1_case",
      [](int markers_per_part, int num_points, uint64_t seed) {
        label::Table1Case tc = label::MakeTable1Case(markers_per_part, num_points, seed);
        py::tuple s = SceneTuple(tc.scene);
        return py::make_tuple(tc.model, s[0], s[1]);
      },
      py::arg("markers_per_part"), py::arg("num_points"), py::arg("seed"));
  py::class_<label::ArticulatedBody>(m, "ArticulatedBody")
      .def_static("full_body_48", &label::ArticulatedBody::FullBody48, py::arg("seed"))
      .def_static("table3", &label::ArticulatedBody::Table3, py::arg("seed"))
      .def_property_readonly("model", &label::ArticulatedBody::model)
      .def(
          "sample",
          [](const label::ArticulatedBody& b, uint64_t seed, double dropout, int ghosts, double noise_mm) {
            std::mt19937_64 rng(seed);
            return SceneTuple(b.Sample(rng, dropout, ghosts, noise_mm));
          },
          py::arg("seed"), py::arg("dropout") = 0.0, py::arg("ghosts") = 0, py::arg("noise_mm") = 0.0)
      .def(
          "motion",
          [](const label::ArticulatedBody& b, double t, uint64_t seed, double dropout, int ghosts, double noise_mm) {
            std::mt19937_64 rng(seed);
            return SceneTuple(label::MakeScene(b.Motion(t), rng, dropout, ghosts, noise_mm));
          },
          py::arg("t"), py::arg("seed"), py::arg("dropout") = 0.0, py::arg("ghosts") = 0, py::arg("noise_mm") = 0.0);

  // Scenes of several subjects (scene.h): (body, marker_subject, part_subject, first_marker, first_part).
  m.def(
      "make_scene_model",
      [](const std::vector<std::string>& names, const std::vector<BodyModel>& models) {
        if (names.size() != models.size())
          throw std::invalid_argument("make_scene_model: " + std::to_string(names.size()) + " names for " +
                                      std::to_string(models.size()) + " models");
        std::vector<label::SceneSubject> subjects;
        for (size_t k = 0; k < names.size(); ++k) subjects.push_back({names[k], models[k]});
        label::SceneModel s = label::MakeSceneModel(subjects);
        return py::make_tuple(s.body, s.marker_subject, s.part_subject, s.first_marker, s.first_part);
      },
      py::arg("names"), py::arg("models"));
  m.def("numbered_subject_names", &label::NumberedSubjectNames, py::arg("base"), py::arg("count"));
}

}  // namespace ptm::bindings
