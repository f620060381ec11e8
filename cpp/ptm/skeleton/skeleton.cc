#include "ptm/skeleton/skeleton.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <deque>
#include <stdexcept>

#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace ptm::skeleton {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d AxisRotation(int axis, double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

// Angle of the rotation about unit `axis` that takes x to y (both projected on the plane
// normal to the axis); `norm` receives the smaller projected length.
double AngleAbout(const Eigen::Vector3d& axis, const Eigen::Vector3d& x, const Eigen::Vector3d& y, double* norm) {
  const Eigen::Vector3d xp = x - axis.dot(x) * axis, yp = y - axis.dot(y) * axis;
  if (norm) *norm = std::min(xp.norm(), yp.norm());
  return std::atan2(axis.dot(xp.cross(yp)), xp.dot(yp));
}

double Wrap(double a) {  // to (-pi, pi]
  a = std::remainder(a, 2 * kPi);
  return a <= -kPi ? a + 2 * kPi : a;
}

// a shifted by a multiple of 2 pi to lie nearest `ref`.
double Nearest(double a, double ref) { return ref + Wrap(a - ref); }

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Vector3d LogRotation(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d ExpRotation(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity() + Skew(w);
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

Eigen::Vector3d Orthogonal(const Eigen::Vector3d& v, const Eigen::Vector3d& unit) { return v - unit.dot(v) * unit; }

bool NameStartsRight(const std::string& name) {
  std::string s;
  for (char c : name) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s.rfind("right", 0) == 0 || s.rfind("r_", 0) == 0 || (s.size() > 1 && s[0] == 'r' && s.rfind("root", 0) != 0);
}
bool NameStartsLeft(const std::string& name) {
  std::string s;
  for (char c : name) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s.rfind("left", 0) == 0 || s.rfind("l_", 0) == 0 || (s.size() > 1 && s[0] == 'l');
}

}  // namespace

std::string RotationSequence::Name() const {
  std::string s;
  for (int a : axes) s += static_cast<char>('X' + a);
  return s;
}

RotationSequence ParseSequence(const std::string& text) {
  RotationSequence seq;
  if (text.size() != 3) throw std::invalid_argument("rotation sequence '" + text + "': expected three axes, e.g. ZXY");
  for (int k = 0; k < 3; ++k) {
    const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(text[k])));
    if (c < 'X' || c > 'Z') throw std::invalid_argument("rotation sequence '" + text + "': axes are X, Y or Z");
    seq.axes[k] = c - 'X';
  }
  if (seq.axes[0] == seq.axes[1] || seq.axes[1] == seq.axes[2])
    throw std::invalid_argument("rotation sequence '" + text + "': consecutive axes must differ");
  return seq;
}

Eigen::Matrix3d ComposeAngles(const Eigen::Vector3d& q, const RotationSequence& seq) {
  return AxisRotation(seq.axes[0], q[0]) * AxisRotation(seq.axes[1], q[1]) * AxisRotation(seq.axes[2], q[2]);
}

// R = R_i(a) R_j(b) R_k(c). Since R_i(a) fixes e_i and R_k(c) fixes e_k:
//   e_i . R e_k = e_i . R_j(b) e_k      (a function of b alone: s sin b for Cardan, cos b proper)
//   R e_k = R_i(a) (R_j(b) e_k)         (a: the turn about e_i)
//   R^T e_i = R_k(-c) (R_j(b)^T e_i)    (c: the turn about e_k)
// Gimbal lock: R_j(b) e_k parallel to e_i, where only a + c (or a - c) is determined.
AnglesResult DecomposeAngles(const Eigen::Matrix3d& R, const RotationSequence& seq, const Eigen::Vector3d* previous,
                             double gimbal_tolerance_rad) {
  const int i = seq.axes[0], j = seq.axes[1], k = seq.axes[2];
  const Eigen::Vector3d ei = Eigen::Vector3d::Unit(i), ej = Eigen::Vector3d::Unit(j), ek = Eigen::Vector3d::Unit(k);
  const double d = std::clamp(ei.dot(R * ek), -1.0, 1.0);
  double b;
  if (seq.proper()) {
    b = std::acos(d);
  } else {
    const double s = ei.dot(ej.cross(ek));
    b = std::asin(s * d);
  }
  AnglesResult out;
  auto solve = [&](double bb, double a_fixed, bool locked) {
    const Eigen::Matrix3d Rj = AxisRotation(j, bb);
    double a, c;
    if (!locked) {
      a = AngleAbout(ei, Rj * ek, R * ek, nullptr);
      c = -AngleAbout(ek, Rj.transpose() * ei, R.transpose() * ei, nullptr);
    } else {
      a = a_fixed;
      const Eigen::Matrix3d Rk = (AxisRotation(i, a) * Rj).transpose() * R;
      const Eigen::Vector3d x = Eigen::Vector3d::Unit((k + 1) % 3);
      c = AngleAbout(ek, x, Rk * x, nullptr);
    }
    return Eigen::Vector3d(a, bb, c);
  };
  // Distance of b from the singular value: |cos b| (Cardan) or |sin b| (proper).
  const double singular = seq.proper() ? std::abs(std::sin(b)) : std::abs(std::cos(b));
  out.gimbal = singular < std::sin(gimbal_tolerance_rad);
  const double a_prev = previous ? (*previous)[0] : 0.0;
  Eigen::Vector3d q1 = solve(b, a_prev, out.gimbal);
  if (!previous) {
    out.angles_rad = q1;
    return out;
  }
  // The other solution: (a + pi, pi - b, c + pi) Cardan, (a + pi, -b, c + pi) proper; at gimbal
  // lock it is the same rotation with b mirrored, and a held.
  const double b2 = seq.proper() ? -b : kPi - b;
  Eigen::Vector3d q2 = out.gimbal ? solve(b2, a_prev, true) : Eigen::Vector3d(q1[0] + kPi, b2, q1[2] + kPi);
  for (int m = 0; m < 3; ++m) {
    q1[m] = Nearest(q1[m], (*previous)[m]);
    q2[m] = Nearest(q2[m], (*previous)[m]);
  }
  // The other solution only near the singularity (the principal middle angle within 45 deg of
  // it): a motion through gimbal lock stays continuous, and a frame that once led onto the other
  // branch (a wrong pose) does not keep every later frame there.
  const bool near_singular = singular < std::sqrt(0.5);
  const bool other = near_singular && (q2 - *previous).squaredNorm() < (q1 - *previous).squaredNorm();
  out.angles_rad = other ? q2 : q1;
  return out;
}

int Skeleton::FindBone(const std::string& name) const {
  for (int b = 0; b < num_bones(); ++b)
    if (bones[b].name == name) return b;
  return -1;
}

std::optional<HingeAxis> FitHingeAxis(const Eigen::Matrix3d* rot_a, const Eigen::Matrix3d* rot_b, int num_frames,
                                      int min_frames) {
  if (num_frames < min_frames) return std::nullopt;
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  for (int f = 0; f < num_frames; ++f) {
    Eigen::Matrix<double, 3, 6> A;
    A << rot_a[f], -rot_b[f];
    N.noalias() += A.transpose() * A;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(N);
  const Eigen::Matrix<double, 6, 1> v = eig.eigenvectors().col(0);
  const double l0 = std::max(eig.eigenvalues()[0], 0.0), l1 = std::max(eig.eigenvalues()[1], 1e-300);
  HingeAxis h;
  h.axis_a = v.head<3>().normalized();
  h.axis_b = v.tail<3>().normalized();
  h.ratio = std::sqrt(l0 / l1);
  h.frames = num_frames;
  return h;
}

Skeleton BuildSkeleton(const label::BodyModel& model, const SkeletonOptions& options) {
  const int P = model.num_parts();
  auto part_index = [&](const std::string& name) {
    for (int p = 0; p < P; ++p)
      if (model.parts[p].name == name) return p;
    return -1;
  };
  // Adjacency through jointed links.
  struct Edge {
    int other, link;
  };
  std::vector<std::vector<Edge>> adj(P);
  for (int l = 0; l < static_cast<int>(model.links.size()); ++l) {
    const auto& lk = model.links[l];
    if (lk.joints.empty() || lk.part_a < 0 || lk.part_b < 0 || lk.part_a >= P || lk.part_b >= P) continue;
    adj[lk.part_a].push_back({lk.part_b, l});
    adj[lk.part_b].push_back({lk.part_a, l});
  }
  int root = -1;
  if (!options.root.empty()) {
    root = part_index(options.root);
    if (root < 0) throw std::invalid_argument("skeleton root '" + options.root + "': no such part in the body model");
  } else {
    root = part_index("pelvis");
    if (root < 0) {
      root = 0;
      for (int p = 1; p < P; ++p)
        if (adj[p].size() > adj[root].size()) root = p;
    }
  }
  if (root < 0 || adj[root].empty())
    throw std::invalid_argument("skeleton: the body model has no link with a joint at its root part (refit with "
                                "`ptmocap model fit`, which solves the joints)");
  Skeleton sk;
  sk.num_parts = P;
  // Lab frame L: Y = up, X = the lab axis most perpendicular to up, Z = X x Y.
  {
    const Eigen::Vector3d up = model.up.normalized();
    int ax = 0;
    for (int a = 1; a < 3; ++a)
      if (std::abs(up[a]) < std::abs(up[ax])) ax = a;
    const Eigen::Vector3d x = Orthogonal(Eigen::Vector3d::Unit(ax), up).normalized();
    sk.world_from_lab.col(0) = x;
    sk.world_from_lab.col(1) = up;
    sk.world_from_lab.col(2) = x.cross(up);
  }
  // Breadth-first tree.
  std::vector<int> bone_of_part(P, -1);
  std::deque<int> queue{root};
  {
    Bone b;
    b.name = model.parts[root].name;
    b.part = root;
    b.kind = JointKind::kRoot;
    sk.bones.push_back(b);
    bone_of_part[root] = 0;
  }
  std::vector<int> link_of_bone{-1};
  while (!queue.empty()) {
    const int p = queue.front();
    queue.pop_front();
    for (const Edge& e : adj[p]) {
      if (bone_of_part[e.other] >= 0) continue;
      const auto& lk = model.links[e.link];
      const auto& j = lk.joints.front();
      const bool p_is_a = lk.part_a == p;
      Bone b;
      b.name = model.parts[e.other].name;
      b.part = e.other;
      b.parent = bone_of_part[p];
      b.joint_in_parent_part = p_is_a ? j.local_a : j.local_b;
      b.joint_in_part = p_is_a ? j.local_b : j.local_a;
      if (j.sigma_mm > 0) b.joint_sigma_mm = std::max(j.sigma_mm, 0.5);
      if (lk.rel_kappa > 0) {
        const Eigen::Quaterniond q(lk.rel_rotation[0], lk.rel_rotation[1], lk.rel_rotation[2], lk.rel_rotation[3]);
        const Eigen::Matrix3d a_from_b = q.normalized().toRotationMatrix();
        b.mean_parent_from_part = p_is_a ? a_from_b : Eigen::Matrix3d(a_from_b.transpose());
        b.rotation_sigma_rad = 1.0 / std::sqrt(lk.rel_kappa);
      }
      bone_of_part[e.other] = sk.num_bones();
      sk.bones.push_back(b);
      link_of_bone.push_back(e.link);
      queue.push_back(e.other);
    }
  }
  // Hinges: axis in the parent and child part frames, by child name.
  std::vector<Eigen::Vector3d> hinge_parent(sk.num_bones(), Eigen::Vector3d::Zero());
  for (const auto& [name, h] : options.hinges) {
    const int bi = sk.FindBone(name);
    if (bi < 0) throw std::invalid_argument("skeleton hinge '" + name + "': no such bone");
    if (bi == 0) throw std::invalid_argument("skeleton hinge '" + name + "': the root has no proximal joint");
    if (!(h.ratio <= options.hinge_max_ratio)) continue;
    const auto& lk = model.links[link_of_bone[bi]];
    const bool child_is_b = lk.part_b == sk.bones[bi].part;
    sk.bones[bi].kind = JointKind::kHinge;
    sk.bones[bi].hinge_axis_in_part = (child_is_b ? h.axis_b : h.axis_a).normalized();
    hinge_parent[bi] = (child_is_b ? h.axis_a : h.axis_b).normalized();
  }
  // Sequences.
  const RotationSequence def = ParseSequence(options.default_sequence);
  for (Bone& b : sk.bones) b.sequence = def;
  for (const auto& [name, text] : options.sequences) {
    const int bi = sk.FindBone(name);
    if (bi < 0) throw std::invalid_argument("skeleton sequence for '" + name + "': no such bone");
    sk.bones[bi].sequence = ParseSequence(text);
  }
  // Children per bone.
  std::vector<std::vector<int>> children(sk.num_bones());
  for (int bi = 1; bi < sk.num_bones(); ++bi) children[sk.bones[bi].parent].push_back(bi);
  // Segment frames, parents first (the order of the bones).
  for (int bi = 0; bi < sk.num_bones(); ++bi) {
    Bone& b = sk.bones[bi];
    const auto& part = model.parts[b.part];
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& v : part.local_mm) centroid += v;
    centroid /= std::max<size_t>(1, part.local_mm.size());
    Eigen::Vector3d distal = Eigen::Vector3d::Zero();
    for (int c : children[bi]) distal += sk.bones[c].joint_in_parent_part;
    if (!children[bi].empty()) distal /= static_cast<double>(children[bi].size());
    if (bi == 0) b.joint_in_part = children[bi].empty() ? centroid : distal;
    b.length_mm = children[bi].empty() ? 0.0 : (b.joint_in_part - distal).norm();
    // Y.
    Eigen::Vector3d y;
    if (bi == 0) {
      y = part.up_kappa > 0 && part.up_local.norm() > 0.5 ? part.up_local : Eigen::Vector3d::UnitZ();
    } else {
      const Eigen::Vector3d to = children[bi].empty() ? centroid : distal;
      y = b.joint_in_part - to;
      if (y.norm() < 1e-6) y = Eigen::Vector3d::UnitZ();
      // Superior, like the parent's Y in the mean pose: a trunk above the pelvis points from its
      // proximal joint to its distal one, a hanging limb the other way.
      const Eigen::Vector3d parent_y =
          b.mean_parent_from_part.transpose() * sk.bones[b.parent].part_from_segment.col(1);
      if (y.dot(parent_y) < 0) y = -y;
    }
    y.normalize();
    // Z: candidates in order of preference.
    Eigen::Vector3d carried = Eigen::Vector3d::Zero();  // parent's Z carried by the mean rotation
    if (bi > 0) {
      const Bone& pb = sk.bones[b.parent];
      carried = b.mean_parent_from_part.transpose() * (pb.part_from_segment.col(2));
    }
    Eigen::Vector3d z = Eigen::Vector3d::Zero();
    if (b.kind == JointKind::kHinge) {
      z = b.hinge_axis_in_part;
    } else {
      for (int c : children[bi])
        if (sk.bones[c].kind == JointKind::kHinge) z = hinge_parent[c];
    }
    if (bi == 0) {
      // Lateral: between the two child joints farthest apart across Y, towards a right child.
      double best = 0;
      for (size_t u = 0; u < children[0].size(); ++u)
        for (size_t w = u + 1; w < children[0].size(); ++w) {
          const Bone& cu = sk.bones[children[0][u]];
          const Bone& cw = sk.bones[children[0][w]];
          const Eigen::Vector3d dv = Orthogonal(cw.joint_in_parent_part - cu.joint_in_parent_part, y);
          if (dv.norm() > best) {
            best = dv.norm();
            const bool flip = NameStartsRight(cu.name) && NameStartsLeft(cw.name);
            z = flip ? Eigen::Vector3d(-dv) : dv;
          }
        }
    }
    if (z.norm() > 0 && bi > 0 && carried.norm() > 0 && z.dot(carried) < 0) z = -z;
    if (Orthogonal(z, y).norm() < 0.1 * z.norm() || z.norm() == 0) z = carried;
    if (Orthogonal(z, y).norm() < 1e-3) {
      // Fallback: the part axis most perpendicular to Y.
      int ax = 0;
      for (int a = 1; a < 3; ++a)
        if (std::abs(y[a]) < std::abs(y[ax])) ax = a;
      z = Eigen::Vector3d::Unit(ax);
    }
    z = Orthogonal(z, y).normalized();
    b.part_from_segment.col(0) = y.cross(z);
    b.part_from_segment.col(1) = y;
    b.part_from_segment.col(2) = z;
    if (bi > 0) {
      const Bone& pb = sk.bones[b.parent];
      b.offset_in_parent_segment = pb.part_from_segment.transpose() * (b.joint_in_parent_part - pb.joint_in_part);
    }
  }
  return sk;
}

void PosesFromLabel(const label::LabelResult& result, std::vector<PartPose>* out) {
  out->resize(result.parts.size());
  for (size_t p = 0; p < result.parts.size(); ++p) {
    (*out)[p].found = result.parts[p].found;
    (*out)[p].world_from_part = result.parts[p].world_from_part;
  }
}

SkeletonSolver::SkeletonSolver(Skeleton skeleton, SolverOptions options)
    : skeleton_(std::move(skeleton)), options_(options) {
  bone_of_part_.assign(skeleton_.num_parts, -1);
  for (int b = 0; b < skeleton_.num_bones(); ++b) bone_of_part_[skeleton_.bones[b].part] = b;
  Reset();
}

void SkeletonSolver::Reset() {
  have_previous_ = false;
  previous_relative_.assign(skeleton_.num_bones(), Eigen::Matrix3d::Identity());
  previous_relative_valid_.assign(skeleton_.num_bones(), 0);
}

// Gauss-Newton over the missing bones' part poses (rotation as a left perturbation, and
// translation), the found ones held. Residuals per non-root bone touching a missing part:
//   joint gap   (R_p c_p + t_p - R_b c_b - t_b) / sigma_joint                (3)
//   rotation    log(T^T R_p^T R_b) / sigma_rot, T the target parent_from_part  (3)
bool SkeletonSolver::FitMissing(std::vector<PartPose>* poses, std::vector<char>* estimated, int* iterations) {
  const int B = skeleton_.num_bones();
  auto& ps = *poses;
  std::vector<int> var(B, -1);  // bone -> variable block
  std::vector<char> ready(B, 0);
  int nv = 0;
  for (int b = 0; b < B; ++b) ready[b] = ps[skeleton_.bones[b].part].found;
  auto target = [&](int b) -> Eigen::Matrix3d {
    return previous_relative_valid_[b] ? previous_relative_[b] : skeleton_.bones[b].mean_parent_from_part;
  };
  // Initialise outward from the found parts; a bone reached from no found part stays invalid.
  bool grew = true;
  while (grew) {
    grew = false;
    for (int b = 0; b < B; ++b) {
      if (ready[b]) continue;
      const Bone& bone = skeleton_.bones[b];
      label::RigidTransform& x = ps[bone.part].world_from_part;
      if (bone.parent >= 0 && ready[bone.parent]) {
        const auto& pp = ps[skeleton_.bones[bone.parent].part].world_from_part;
        x.rotation = pp.rotation * target(b);
        x.translation = pp * bone.joint_in_parent_part - x.rotation * bone.joint_in_part;
      } else {
        int c = -1;
        for (int k = 0; k < B && c < 0; ++k)
          if (skeleton_.bones[k].parent == b && ready[k]) c = k;
        if (c < 0) continue;
        const Bone& cb = skeleton_.bones[c];
        const auto& pc = ps[cb.part].world_from_part;
        x.rotation = pc.rotation * target(c).transpose();
        x.translation = pc * cb.joint_in_part - x.rotation * cb.joint_in_parent_part;
      }
      ready[b] = 1;
      var[b] = nv++;
      (*estimated)[b] = 1;
      grew = true;
    }
  }
  if (nv == 0) return false;
  const int n = 6 * nv;
  Eigen::MatrixXd H(n, n);
  Eigen::VectorXd g(n);
  int it = 0;
  for (; it < options_.max_iterations; ++it) {
    H.setZero();
    g.setZero();
    for (int b = 1; b < B; ++b) {
      const Bone& bone = skeleton_.bones[b];
      const int vb = var[b], vp = var[bone.parent];
      if ((vb < 0 && vp < 0) || !ready[b] || !ready[bone.parent]) continue;
      const auto& xp = ps[skeleton_.bones[bone.parent].part].world_from_part;
      const auto& xb = ps[bone.part].world_from_part;
      // Joint gap.
      const Eigen::Vector3d wp = xp.rotation * bone.joint_in_parent_part, wb = xb.rotation * bone.joint_in_part;
      const double wj = 1.0 / bone.joint_sigma_mm;
      const Eigen::Vector3d r = wj * (wp + xp.translation - wb - xb.translation);
      Eigen::Matrix<double, 3, 12> J = Eigen::Matrix<double, 3, 12>::Zero();
      J.block<3, 3>(0, 0) = -wj * Skew(wp);
      J.block<3, 3>(0, 3) = wj * Eigen::Matrix3d::Identity();
      J.block<3, 3>(0, 6) = wj * Skew(wb);
      J.block<3, 3>(0, 9) = -wj * Eigen::Matrix3d::Identity();
      // Rotation towards the target relative rotation.
      const double sigma_r = previous_relative_valid_[b]
                                 ? options_.continuity_sigma_rad
                                 : (bone.rotation_sigma_rad > 0 ? bone.rotation_sigma_rad : options_.prior_sigma_rad);
      const double wr = 1.0 / sigma_r;
      const Eigen::Vector3d rr = wr * LogRotation(target(b).transpose() * xp.rotation.transpose() * xb.rotation);
      Eigen::Matrix<double, 3, 12> Jr = Eigen::Matrix<double, 3, 12>::Zero();
      Jr.block<3, 3>(0, 0) = -wr * xb.rotation.transpose();
      Jr.block<3, 3>(0, 6) = wr * xb.rotation.transpose();
      const int blocks[2] = {vp, vb};
      for (int u = 0; u < 2; ++u) {
        if (blocks[u] < 0) continue;
        const auto Ju = J.middleCols<6>(6 * u), Jru = Jr.middleCols<6>(6 * u);
        g.segment<6>(6 * blocks[u]) += Ju.transpose() * r + Jru.transpose() * rr;
        for (int w = 0; w < 2; ++w) {
          if (blocks[w] < 0) continue;
          H.block<6, 6>(6 * blocks[u], 6 * blocks[w]) +=
              Ju.transpose() * J.middleCols<6>(6 * w) + Jru.transpose() * Jr.middleCols<6>(6 * w);
        }
      }
    }
    H.diagonal().array() += 1e-9;
    const Eigen::VectorXd step = -H.ldlt().solve(g);
    if (!step.allFinite()) break;
    for (int b = 0; b < B; ++b) {
      if (var[b] < 0) continue;
      auto& x = ps[skeleton_.bones[b].part].world_from_part;
      x.rotation = ExpRotation(step.segment<3>(6 * var[b])) * x.rotation;
      x.translation += step.segment<3>(6 * var[b] + 3);
    }
    if (step.norm() < 1e-6) {
      ++it;
      break;
    }
  }
  *iterations = it;
  for (int b = 0; b < B; ++b)
    if (var[b] >= 0) ps[skeleton_.bones[b].part].found = true;
  return true;
}

void SkeletonSolver::Solve(const PartPose* poses, SkeletonFrame* out) {
  const int B = skeleton_.num_bones();
  std::vector<PartPose> ps(poses, poses + skeleton_.num_parts);
  std::vector<char> estimated(B, 0);
  out->bones.resize(B);
  out->iterations = 0;
  bool missing = false;
  for (const Bone& b : skeleton_.bones) missing |= !ps[b.part].found;
  if (missing) FitMissing(&ps, &estimated, &out->iterations);
  out->num_estimated = 0;
  for (int b = 0; b < B; ++b) {
    const Bone& bone = skeleton_.bones[b];
    BoneState& s = out->bones[b];
    const PartPose& pp = ps[bone.part];
    s.valid = pp.found && (bone.parent < 0 || out->bones[bone.parent].valid);
    s.estimated = estimated[b];
    s.gimbal = false;
    if (!s.valid) {
      previous_relative_valid_[b] = 0;
      continue;
    }
    out->num_estimated += s.estimated;
    s.world_from_segment = pp.world_from_part.rotation * bone.part_from_segment;
    Eigen::Matrix3d rel;
    if (bone.parent < 0) {
      s.joint_in_world = pp.world_from_part * bone.joint_in_part;
      rel = skeleton_.world_from_lab.transpose() * s.world_from_segment;
    } else {
      const BoneState& ps_parent = out->bones[bone.parent];
      s.joint_in_world = ps_parent.joint_in_world + ps_parent.world_from_segment * bone.offset_in_parent_segment;
      rel = ps_parent.world_from_segment.transpose() * s.world_from_segment;
      previous_relative_[b] = ps[skeleton_.bones[bone.parent].part].world_from_part.rotation.transpose() *
                              pp.world_from_part.rotation;
      previous_relative_valid_[b] = 1;
    }
    const bool prev = have_previous_ && previous_.bones[b].valid;
    const AnglesResult a =
        DecomposeAngles(rel, bone.sequence, prev ? &previous_.bones[b].angles_rad : nullptr, options_.gimbal_tolerance_rad);
    s.angles_rad = a.angles_rad;
    s.gimbal = a.gimbal;
  }
  previous_ = *out;
  have_previous_ = true;
}

}  // namespace ptm::skeleton
