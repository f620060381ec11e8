// Bindings of ptm::skeleton: type conversion only. Python-facing API: ptmocap.skeleton.
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "common.h"
#include "ptm/skeleton/skeleton.h"

namespace py = pybind11;

namespace ptm::bindings {

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<Eigen::Matrix3d> Rotations(const Array& a, const char* what) {
  if (a.ndim() != 3 || a.shape(1) != 3 || a.shape(2) != 3)
    throw std::invalid_argument(std::string(what) + " must have shape (F, 3, 3)");
  std::vector<Eigen::Matrix3d> out(a.shape(0));
  auto r = a.unchecked<3>();
  for (py::ssize_t f = 0; f < a.shape(0); ++f)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) out[f](i, j) = r(f, i, j);
  return out;
}

const char* KindName(skeleton::JointKind k) {
  switch (k) {
    case skeleton::JointKind::kRoot: return "root";
    case skeleton::JointKind::kHinge: return "hinge";
    default: return "ball";
  }
}

}  // namespace

void BindSkeleton(py::module_& m) {
  using namespace ptm::skeleton;
  py::class_<HingeAxis>(m, "HingeAxis")
      .def(py::init<>())
      .def_readwrite("axis_a", &HingeAxis::axis_a)
      .def_readwrite("axis_b", &HingeAxis::axis_b)
      .def_readwrite("ratio", &HingeAxis::ratio)
      .def_readwrite("frames", &HingeAxis::frames);

  m.def(
      "fit_hinge_axis",
      [](const Array& rot_a, const Array& rot_b, int min_frames) -> std::optional<HingeAxis> {
        const auto a = Rotations(rot_a, "rot_a"), b = Rotations(rot_b, "rot_b");
        if (a.size() != b.size()) throw std::invalid_argument("rot_a and rot_b must have the same number of frames");
        return FitHingeAxis(a.data(), b.data(), static_cast<int>(a.size()), min_frames);
      },
      py::arg("rot_a"), py::arg("rot_b"), py::arg("min_frames") = 20);

  m.def(
      "compose_angles",
      [](const Eigen::Vector3d& q, const std::string& seq) { return ComposeAngles(q, ParseSequence(seq)); },
      py::arg("angles_rad"), py::arg("sequence"));
  m.def(
      "decompose_angles",
      [](const Eigen::Matrix3d& R, const std::string& seq, std::optional<Eigen::Vector3d> previous, double tol) {
        const AnglesResult r = DecomposeAngles(R, ParseSequence(seq), previous ? &*previous : nullptr, tol);
        return py::make_tuple(r.angles_rad, r.gimbal);
      },
      py::arg("rotation"), py::arg("sequence"), py::arg("previous") = std::nullopt,
      py::arg("gimbal_tolerance_rad") = 1e-6);

  py::class_<Bone>(m, "Bone")
      .def_readonly("name", &Bone::name)
      .def_readonly("part", &Bone::part)
      .def_readonly("parent", &Bone::parent)
      .def_property_readonly("kind", [](const Bone& b) { return KindName(b.kind); })
      .def_readonly("joint_in_parent_part", &Bone::joint_in_parent_part)
      .def_readonly("joint_in_part", &Bone::joint_in_part)
      .def_readonly("part_from_segment", &Bone::part_from_segment)
      .def_readonly("hinge_axis_in_part", &Bone::hinge_axis_in_part)
      .def_property_readonly("sequence", [](const Bone& b) { return b.sequence.Name(); })
      .def_readonly("offset_in_parent_segment", &Bone::offset_in_parent_segment)
      .def_readonly("length_mm", &Bone::length_mm);

  py::class_<Skeleton>(m, "SkeletonData")
      .def_readonly("bones", &Skeleton::bones)
      .def_readonly("world_from_lab", &Skeleton::world_from_lab)
      .def_readonly("num_parts", &Skeleton::num_parts);

  m.def(
      "build_skeleton",
      [](const label::BodyModel& model, const std::string& root, const std::vector<std::pair<std::string, HingeAxis>>& hinges,
         double hinge_max_ratio, const std::string& default_sequence,
         const std::vector<std::pair<std::string, std::string>>& sequences) {
        SkeletonOptions o;
        o.root = root;
        o.hinges = hinges;
        o.hinge_max_ratio = hinge_max_ratio;
        o.default_sequence = default_sequence;
        o.sequences = sequences;
        return BuildSkeleton(model, o);
      },
      py::arg("model"), py::arg("root") = "", py::arg("hinges") = std::vector<std::pair<std::string, HingeAxis>>{},
      py::arg("hinge_max_ratio") = 1.0, py::arg("default_sequence") = "ZXY",
      py::arg("sequences") = std::vector<std::pair<std::string, std::string>>{});

  py::class_<SkeletonSolver>(m, "SkeletonSolver")
      .def(py::init([](Skeleton sk, double continuity_sigma_rad, double prior_sigma_rad, int max_iterations) {
             SolverOptions o;
             o.continuity_sigma_rad = continuity_sigma_rad;
             o.prior_sigma_rad = prior_sigma_rad;
             o.max_iterations = max_iterations;
             if (!(continuity_sigma_rad > 0) || !(prior_sigma_rad > 0) || max_iterations < 1)
               throw std::invalid_argument("SkeletonSolver: sigmas must be > 0 and max_iterations >= 1");
             return SkeletonSolver(std::move(sk), o);
           }),
           py::arg("skeleton"), py::arg("continuity_sigma_rad") = 0.1, py::arg("prior_sigma_rad") = 0.5,
           py::arg("max_iterations") = 10)
      .def("reset", &SkeletonSolver::Reset)
      // rotations (F, P, 3, 3), translations (F, P, 3) world_from_part (mm), found (F, P): one
      // row per body-model part. Returns a dict of arrays over the bones B.
      .def("solve_batch", [](SkeletonSolver& s, const Array& rotations, const Array& translations,
                             const py::array_t<bool, py::array::c_style | py::array::forcecast>& found) {
        const int P = s.skeleton().num_parts, B = s.skeleton().num_bones();
        if (rotations.ndim() != 4 || rotations.shape(1) != P || rotations.shape(2) != 3 || rotations.shape(3) != 3)
          throw std::invalid_argument("rotations must have shape (F, " + std::to_string(P) + ", 3, 3)");
        const py::ssize_t F = rotations.shape(0);
        if (translations.ndim() != 3 || translations.shape(0) != F || translations.shape(1) != P ||
            translations.shape(2) != 3)
          throw std::invalid_argument("translations must have shape (F, " + std::to_string(P) + ", 3)");
        if (found.ndim() != 2 || found.shape(0) != F || found.shape(1) != P)
          throw std::invalid_argument("found must have shape (F, " + std::to_string(P) + ")");
        py::array_t<bool> valid({F, py::ssize_t(B)}), estimated({F, py::ssize_t(B)}), gimbal({F, py::ssize_t(B)});
        py::array_t<double> angles({F, py::ssize_t(B), py::ssize_t(3)}), joints({F, py::ssize_t(B), py::ssize_t(3)});
        py::array_t<double> segments({F, py::ssize_t(B), py::ssize_t(3), py::ssize_t(3)});
        py::array_t<int32_t> iterations(F);
        auto R = rotations.unchecked<4>();
        auto T = translations.unchecked<3>();
        auto fd = found.unchecked<2>();
        auto v = valid.mutable_unchecked<2>(), e = estimated.mutable_unchecked<2>(), g = gimbal.mutable_unchecked<2>();
        auto an = angles.mutable_unchecked<3>(), jn = joints.mutable_unchecked<3>();
        auto sg = segments.mutable_unchecked<4>();
        auto it = iterations.mutable_unchecked<1>();
        {
          py::gil_scoped_release release;
          std::vector<PartPose> poses(P);
          SkeletonFrame out;
          for (py::ssize_t f = 0; f < F; ++f) {
            for (int p = 0; p < P; ++p) {
              poses[p].found = fd(f, p);
              for (int i = 0; i < 3; ++i) {
                poses[p].world_from_part.translation[i] = T(f, p, i);
                for (int j = 0; j < 3; ++j) poses[p].world_from_part.rotation(i, j) = R(f, p, i, j);
              }
              if (poses[p].found && !(poses[p].world_from_part.rotation.allFinite() &&
                                      poses[p].world_from_part.translation.allFinite()))
                poses[p].found = false;
            }
            s.Solve(poses.data(), &out);
            it(f) = out.iterations;
            for (int b = 0; b < B; ++b) {
              const BoneState& st = out.bones[b];
              v(f, b) = st.valid;
              e(f, b) = st.estimated;
              g(f, b) = st.gimbal;
              for (int i = 0; i < 3; ++i) {
                an(f, b, i) = st.valid ? st.angles_rad[i] : NAN;
                jn(f, b, i) = st.valid ? st.joint_in_world[i] : NAN;
                for (int j = 0; j < 3; ++j) sg(f, b, i, j) = st.valid ? st.world_from_segment(i, j) : NAN;
              }
            }
          }
        }
        py::dict d;
        d["valid"] = valid;
        d["estimated"] = estimated;
        d["gimbal"] = gimbal;
        d["angles_rad"] = angles;
        d["joints_mm"] = joints;
        d["world_from_segment"] = segments;
        d["iterations"] = iterations;
        return d;
      });
}

}  // namespace ptm::bindings
