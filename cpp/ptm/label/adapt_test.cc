#include "ptm/label/adapt.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

// A 4-marker thigh (markers 0-3, tolerance 3 mm) and a 4-marker shank (4-7, 4 mm), a band
// T4-S1 of 95-105 mm and a knee joint (tolerance 6 mm) between them.
BodyModel ThighShank() {
  BodyModel m;
  m.marker_names = {"T1", "T2", "T3", "T4", "S1", "S2", "S3", "S4"};
  m.parts.push_back({"thigh", {0, 1, 2, 3}, {{0, 0, 0}, {60, 30, -150}, {-40, 55, -260}, {10, 20, -380}}, 3.0, {}});
  m.parts.push_back(
      {"shank", {4, 5, 6, 7}, {{0, 0, -480}, {45, 10, -600}, {-35, -5, -640}, {5, 30, -710}}, 4.0, {}});
  LinkModel link{0, 1, {{3, 4, 95.0, 105.0}}, {}};
  link.joints.push_back({Eigen::Vector3d(10, 20, -430), Eigen::Vector3d(10, 20, -430), 6.0});
  m.links.push_back(link);
  m.Check();
  return m;
}

// One labeled frame: both parts found at identity, every marker observed, `offset` added to
// the marker positions (per marker, mm); the input rows are the markers in order.
struct Frame {
  std::vector<double> xyz;
  LabelResult result;
};

Frame MakeFrame(const BodyModel& m, const std::vector<Eigen::Vector3d>& offset) {
  Frame f;
  for (const PartModel& part : m.parts)
    for (size_t v = 0; v < part.markers.size(); ++v) {
      const Eigen::Vector3d x = part.local_mm[v] + offset[part.markers[v]];
      f.xyz.insert(f.xyz.end(), {x(0), x(1), x(2)});
      f.result.assignment.push_back(part.markers[v]);
    }
  f.result.parts.resize(m.parts.size());
  for (PartResult& pr : f.result.parts) {
    pr.found = true;
    pr.num_found = 4;
  }
  return f;
}

std::vector<Eigen::Vector3d> NoOffset(const BodyModel& m) {
  return std::vector<Eigen::Vector3d>(m.num_markers(), Eigen::Vector3d::Zero());
}

AdaptOptions On(double frames = 20.0, double max_factor = 2.0) {
  AdaptOptions o;
  o.adapt_frames = frames;
  o.max_part_factor = o.max_link_factor = max_factor;
  return o;
}

TEST(ToleranceAdapter, GrowingResidualsWidenUpToTheBoundAndNoFurther) {
  const BodyModel m = ThighShank();
  const CompiledBody fit = CompileBody(m, 12);
  ToleranceAdapter adapter(fit, On());
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(0, 2), 3.0);
  double last = 3.0;
  bool grew = false;
  for (int f = 0; f < 400; ++f) {
    std::vector<Eigen::Vector3d> offset = NoOffset(m);
    offset[2] = Eigen::Vector3d(0.02 * f, 0, 0);  // T3 drifts 2 mm per 100 frames, to 8 mm
    const Frame fr = MakeFrame(m, offset);
    adapter.Update(fr.xyz.data(), static_cast<int>(fr.result.assignment.size()), fr.result);
    const double t = adapter.vertex_tolerance(0, 2);
    EXPECT_GE(t, last - 1e-9) << "frame " << f;
    // Ahead of the drift while it is within the bound.
    if (0.02 * f < 6.0) {
      EXPECT_GT(t, 0.02 * f) << "frame " << f;
    }
    grew = grew || t > 3.5;
    last = t;
  }
  EXPECT_TRUE(grew);
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(0, 2), 6.0);  // 2 x the fit's, not the 3 x 8 mm the rms asks
  EXPECT_FLOAT_EQ(adapter.part_tolerance(0), 6.0);
  // The other markers saw no residual: the fit's tolerance.
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(0, 0), 3.0);
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(1, 0), 4.0);
  EXPECT_FLOAT_EQ(adapter.part_tolerance(1), 4.0);
}

TEST(ToleranceAdapter, CalmFramesNarrowBackToTheFit) {
  const BodyModel m = ThighShank();
  const CompiledBody fit = CompileBody(m, 12);
  ToleranceAdapter adapter(fit, On());
  std::vector<Eigen::Vector3d> offset = NoOffset(m);
  offset[2] = Eigen::Vector3d(0, 8, 0);
  const Frame wide = MakeFrame(m, offset), calm = MakeFrame(m, NoOffset(m));
  for (int f = 0; f < 200; ++f) adapter.Update(wide.xyz.data(), 8, wide.result);
  ASSERT_FLOAT_EQ(adapter.vertex_tolerance(0, 2), 6.0);
  double last = 6.0;
  for (int f = 0; f < 200; ++f) {
    adapter.Update(calm.xyz.data(), 8, calm.result);
    EXPECT_LE(adapter.vertex_tolerance(0, 2), last + 1e-9);
    last = adapter.vertex_tolerance(0, 2);
    if (f == 20) {
      EXPECT_LT(last, 6.0);  // narrowing within a time constant
    }
  }
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(0, 2), 3.0);
  EXPECT_FLOAT_EQ(adapter.part_tolerance(0), 3.0);
  // Reset: the fit's at once.
  for (int f = 0; f < 200; ++f) adapter.Update(wide.xyz.data(), 8, wide.result);
  adapter.Reset();
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(0, 2), 3.0);
  EXPECT_EQ(adapter.num_updates(), 0);
}

TEST(ToleranceAdapter, FramesWithARivalOrNoCorroborationDoNotUpdate) {
  const BodyModel m = ThighShank();
  const CompiledBody fit = CompileBody(m, 12);
  std::vector<Eigen::Vector3d> offset = NoOffset(m);
  offset[2] = Eigen::Vector3d(0, 0, 8);
  offset[5] = Eigen::Vector3d(8, 0, 0);
  // Each way a part's labels may be doubtful, for both parts.
  for (int kind = 0; kind < 4; ++kind) {
    ToleranceAdapter adapter(fit, On());
    Frame fr = MakeFrame(m, offset);
    for (PartResult& pr : fr.result.parts) {
      if (kind == 0) pr.num_ambiguous = 1;  // a rival labels a vertex otherwise
      if (kind == 1) pr.continued = true;  // this frame alone was ambiguous
      if (kind == 2) pr.isolated = true, pr.num_found = 3;  // a lone triangle
      if (kind == 3) pr.found = false;
    }
    for (int f = 0; f < 100; ++f) adapter.Update(fr.xyz.data(), 8, fr.result);
    EXPECT_EQ(adapter.num_updates(), 0) << "kind " << kind;
    EXPECT_FLOAT_EQ(adapter.vertex_tolerance(0, 2), 3.0) << "kind " << kind;
    EXPECT_FLOAT_EQ(adapter.vertex_tolerance(1, 1), 4.0) << "kind " << kind;
    EXPECT_FLOAT_EQ(adapter.joint_tolerance(0, 0), 6.0) << "kind " << kind;
  }
  // A lone triangle that the prior tracked is corroborated by it; an ambiguous shank stops only
  // the shank's own updates and the link's.
  ToleranceAdapter adapter(fit, On());
  Frame fr = MakeFrame(m, offset);
  fr.result.parts[0].isolated = true;
  fr.result.parts[0].num_found = 3;
  fr.result.parts[0].tracked = true;
  fr.result.parts[1].num_ambiguous = 2;
  for (int f = 0; f < 100; ++f) adapter.Update(fr.xyz.data(), 8, fr.result);
  EXPECT_GT(adapter.vertex_tolerance(0, 2), 3.0);
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(1, 1), 4.0);
  EXPECT_FLOAT_EQ(adapter.band_max(0, 0), 105.0f);
  // Off: nothing moves.
  ToleranceAdapter off(fit, On(0.0));
  const Frame plain = MakeFrame(m, offset);
  for (int f = 0; f < 100; ++f) off.Update(plain.xyz.data(), 8, plain.result);
  EXPECT_EQ(off.num_updates(), 0);
  EXPECT_FLOAT_EQ(off.vertex_tolerance(0, 2), 3.0);
}

TEST(ToleranceAdapter, BandsAndJointsFollowTheirLinkWithinTheBound) {
  const BodyModel m = ThighShank();
  const CompiledBody fit = CompileBody(m, 12);
  ASSERT_EQ(fit.links[0].size(), 1u);
  ASSERT_EQ(fit.joints[0].size(), 1u);
  ToleranceAdapter adapter(fit, On());
  // The shank slides 6 mm away along the T4-S1 line, rigidly: the band's distance grows to 108.5
  // mm (its fit band 95-105), the knee gap to 6 mm (tolerance 6); the parts' own residuals stay 0.
  const Eigen::Vector3d dir = (m.parts[1].local_mm[0] - m.parts[0].local_mm[3]).normalized();
  const double d0 = (m.parts[1].local_mm[0] - m.parts[0].local_mm[3]).norm();
  for (int f = 0; f <= 300; ++f) {
    const double slide = std::min(6.0, 0.05 * f);
    std::vector<Eigen::Vector3d> offset = NoOffset(m);
    for (int k = 4; k < 8; ++k) offset[k] = slide * dir;
    Frame fr = MakeFrame(m, offset);
    fr.result.parts[1].world_from_part.translation = slide * dir;
    adapter.Update(fr.xyz.data(), 8, fr.result);
    EXPECT_GE(adapter.band_max(0, 0), d0 + slide - 1e-3) << "frame " << f;
  }
  EXPECT_LT(adapter.band_max(0, 0), 110.0f + 1e-3f);  // 100 + 2 x 5 mm at most
  EXPECT_FLOAT_EQ(adapter.band_min(0, 0), 95.0f);  // never narrower than the fit
  EXPECT_GT(adapter.joint_tolerance(0, 0), 9.0);
  EXPECT_LE(adapter.joint_tolerance(0, 0), 12.0);
  EXPECT_DOUBLE_EQ(adapter.joint_tolerance(0, 0), adapter.joint_tolerance(1, 0));  // both directions
  EXPECT_FLOAT_EQ(adapter.band_max(0, 0), adapter.band_max(1, 0));
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(1, 0), 4.0);
  // Applied: the compiled body carries them.
  CompiledBody body = fit;
  ASSERT_TRUE(adapter.changed());
  adapter.Apply(&body);
  EXPECT_FALSE(adapter.changed());
  EXPECT_FLOAT_EQ(body.links[0][0].max_mm, adapter.band_max(0, 0));
  EXPECT_FLOAT_EQ(body.links[1][0].max_mm, adapter.band_max(1, 0));
  EXPECT_DOUBLE_EQ(body.joints[1][0].tolerance_mm, adapter.joint_tolerance(1, 0));
}

TEST(ToleranceAdapter, PartFactorOneKeepsThePartsAndAdaptsTheLinks) {
  const BodyModel m = ThighShank();
  const CompiledBody fit = CompileBody(m, 12);
  AdaptOptions o = On();
  o.max_part_factor = 1.0;
  ToleranceAdapter adapter(fit, o);
  std::vector<Eigen::Vector3d> offset = NoOffset(m);
  offset[2] = Eigen::Vector3d(0, 8, 0);
  for (int k = 4; k < 8; ++k) offset[k] = Eigen::Vector3d(0, 0, -8);  // the shank 8 mm down
  Frame fr = MakeFrame(m, offset);
  fr.result.parts[1].world_from_part.translation = offset[4];
  for (int f = 0; f < 200; ++f) adapter.Update(fr.xyz.data(), 8, fr.result);
  EXPECT_FLOAT_EQ(adapter.vertex_tolerance(0, 2), 3.0);
  EXPECT_FLOAT_EQ(adapter.part_tolerance(0), 3.0);
  EXPECT_GT(adapter.joint_tolerance(0, 0), 6.0);
}

TEST(ToleranceAdapter, ApplyWidensTheTriangleEdgesWithTheirVertices) {
  BodyModel m = ThighShank();
  m.parts[0].marker_tolerance_mm = {1.0, 1.0, 1.0, 1.0};  // edges min(3, 1 + 1) = 2 mm
  const CompiledBody fit = CompileBody(m, 12);
  ToleranceAdapter adapter(fit, On(20.0, 3.0));
  std::vector<Eigen::Vector3d> offset = NoOffset(m);
  offset[2] = Eigen::Vector3d(0, 5, 0);
  const Frame fr = MakeFrame(m, offset);
  for (int f = 0; f < 300; ++f) adapter.Update(fr.xyz.data(), 8, fr.result);
  CompiledBody body = fit;
  adapter.Apply(&body);
  EXPECT_FLOAT_EQ(body.parts[0].vertex_tolerance[2], 3.0f);  // 3 x the fit's 1 mm
  EXPECT_FLOAT_EQ(body.parts[0].vertex_tolerance[0], 1.0f);
  EXPECT_FLOAT_EQ(body.parts[0].tolerance, 3.0f);  // the part's 3 mm already holds the vertex
  for (size_t t = 0; t < fit.parts[0].triangles.size(); ++t) {
    const TriangleSpec& a = fit.parts[0].triangles[t];
    const TriangleSpec& b = body.parts[0].triangles[t];
    // Edges at vertex 2: min(part 3, 1 + 3) = 3 mm; the others keep 2 mm.
    EXPECT_FLOAT_EQ(b.t_ab, (a.a == 2 || a.b == 2) ? 3.0f : 2.0f);
    EXPECT_FLOAT_EQ(b.t_ac, (a.a == 2 || a.c == 2) ? 3.0f : 2.0f);
    EXPECT_FLOAT_EQ(b.t_bc, (a.b == 2 || a.c == 2) ? 3.0f : 2.0f);
  }
  // ScalePartTolerances: every tolerance of the part times the factor.
  CompiledPart scaled = body.parts[0];
  ScalePartTolerances(body.parts[0], 2.0, &scaled);
  EXPECT_FLOAT_EQ(scaled.tolerance, 6.0f);
  EXPECT_FLOAT_EQ(scaled.vertex_tolerance[2], 6.0f);
  EXPECT_FLOAT_EQ(scaled.triangles[0].t_ab, 2.0f * body.parts[0].triangles[0].t_ab);
}

TEST(ToleranceAdapter, IdenticalPartsShareTheirTolerances) {
  BodyModel m;
  m.marker_names = {"A1", "A2", "A3", "B1", "B2", "B3"};
  const std::vector<Eigen::Vector3d> plate = {{0, 0, 0}, {100, 0, 0}, {30, 70, 0}};
  m.parts.push_back({"a", {0, 1, 2}, plate, 3.0, {}});
  m.parts.push_back({"b", {3, 4, 5}, plate, 3.0, {}});
  const CompiledBody fit = CompileBody(m, 12);
  ASSERT_EQ(fit.search_class[1], 0);
  ToleranceAdapter adapter(fit, On());
  std::vector<Eigen::Vector3d> offset(6, Eigen::Vector3d::Zero());
  offset[4] = Eigen::Vector3d(0, 0, 4);  // B2 only
  Frame fr = MakeFrame(m, offset);
  for (PartResult& pr : fr.result.parts) pr.num_found = 3;
  fr.result.parts[0].found = false;
  for (int f = 0; f < 100; ++f) adapter.Update(fr.xyz.data(), 6, fr.result);
  EXPECT_GT(adapter.vertex_tolerance(1, 1), 3.0);
  EXPECT_DOUBLE_EQ(adapter.vertex_tolerance(0, 1), adapter.vertex_tolerance(1, 1));
}

// The ThighShank body moving on (2 mm and 0.2 deg a frame), its shank marker S3 drifting down
// the shank from 0 to `drift_mm` over the first ramp_frames frames, then staying there (skin
// motion the fit never saw); 2 ghosts and 0.2 mm noise a frame.
std::vector<Scene> DriftingShank(const BodyModel& m, int num_frames, int ramp_frames, double drift_mm,
                                 std::mt19937_64& rng) {
  std::vector<Scene> out;
  for (int f = 0; f < num_frames; ++f) {
    RigidTransform t;
    t.rotation = Eigen::AngleAxisd(0.0035 * f, Eigen::Vector3d(0.3, 0.2, 1.0).normalized()).toRotationMatrix();
    t.translation = Eigen::Vector3d(2.0 * f, 0.5 * f, 0);
    std::vector<Eigen::Vector3d> world;
    for (const PartModel& part : m.parts)
      for (size_t v = 0; v < part.markers.size(); ++v) {
        Eigen::Vector3d x = part.local_mm[v];
        if (part.markers[v] == 6) x.z() -= drift_mm * std::min(1.0, f / double(ramp_frames));
        world.push_back(t * x);
      }
    out.push_back(MakeScene(world, rng, 0.0, 2, 0.2));
  }
  return out;
}

// Per frame: whether S3 (marker 6) got its label; wrong labels counted.
std::vector<char> StreamS3(Labeler* lab, const std::vector<Scene>& scenes, int* wrong) {
  std::vector<char> labeled;
  LabelResult prior;
  for (size_t f = 0; f < scenes.size(); ++f) {
    const Scene& s = scenes[f];
    const LabelResult r = lab->Label(s.xyz.data(), s.num_points(), f > 0 ? &prior : nullptr);
    char got = 0;
    for (int k = 0; k < s.num_points(); ++k) {
      if (r.assignment[k] >= 0 && r.assignment[k] != s.truth[k]) ++*wrong;
      if (s.truth[k] == 6 && r.assignment[k] == 6) got = 1;
    }
    labeled.push_back(got);
    prior = r;
  }
  return labeled;
}

TEST(ToleranceAdapter, AStreamKeepsLabelingAMarkerThatDriftsBeyondItsFit) {
  const BodyModel m = ThighShank();
  std::mt19937_64 rng(5);
  // S3 drifts 12 mm (3 x its 4 mm tolerance, 1.5 x the 8 mm a tracked part is allowed) in 150
  // frames, and stays there for 50 more.
  const std::vector<Scene> scenes = DriftingShank(m, 200, 150, 12.0, rng);
  LabelerOptions fixed;
  LabelerOptions adapting, links_only;
  adapting.adapt_frames = links_only.adapt_frames = 20;
  adapting.adapt_part_factor = 2.0;
  Labeler lab_fixed(m, fixed), lab_adapting(m, adapting), lab_links(m, links_only);
  int wrong_fixed = 0, wrong_adapting = 0;
  const std::vector<char> a = StreamS3(&lab_fixed, scenes, &wrong_fixed);
  const std::vector<char> b = StreamS3(&lab_adapting, scenes, &wrong_adapting);
  int wrong_links = 0;
  const std::vector<char> c = StreamS3(&lab_links, scenes, &wrong_links);
  EXPECT_EQ(wrong_fixed, 0);
  EXPECT_EQ(wrong_adapting, 0);
  EXPECT_EQ(wrong_links, 0);
  EXPECT_EQ(a, c);  // the parts' tolerances fixed: as without adaptation
  int lost_fixed = 0, lost_adapting = 0;
  for (int f = 0; f < 200; ++f) {
    lost_fixed += !a[f];
    lost_adapting += !b[f];
    EXPECT_TRUE(b[f]) << "frame " << f;
  }
  EXPECT_EQ(lost_adapting, 0);
  // Fixed tolerances lose it near the end of the drift, and for good.
  EXPECT_GE(lost_fixed, 50);
  for (int f = 150; f < 200; ++f) EXPECT_FALSE(a[f]) << "frame " << f;
  // A new stream (no prior) starts again from the fit's tolerances: S3 at 12 mm is out of them.
  const Scene& last = scenes.back();
  const LabelResult fresh = lab_adapting.Label(last.xyz.data(), last.num_points());
  for (int k = 0; k < last.num_points(); ++k)
    if (last.truth[k] == 6) {
      EXPECT_NE(fresh.assignment[k], 6);
    }
}

TEST(ToleranceAdapter, CalmMotionLabelsAsFixedTolerancesDo) {
  // The 48-marker body in smooth motion with dropout, ghosts and 0.5 mm noise: residuals stay
  // well inside the fit's tolerances, which therefore never move.
  const ArticulatedBody body = ArticulatedBody::FullBody48(9);
  LabelerOptions fixed, adapting;
  adapting.adapt_frames = 20;
  adapting.adapt_part_factor = 2.0;
  Labeler lab_fixed(body.model(), fixed), lab_adapting(body.model(), adapting);
  std::mt19937_64 rng(3);
  LabelResult pa, pb;
  for (int f = 0; f < 150; ++f) {
    const Scene s = MakeScene(body.Motion(f / 100.0), rng, 0.1, 2, 0.5);
    const LabelResult a = lab_fixed.Label(s.xyz.data(), s.num_points(), f > 0 ? &pa : nullptr);
    const LabelResult b = lab_adapting.Label(s.xyz.data(), s.num_points(), f > 0 ? &pb : nullptr);
    EXPECT_EQ(a.assignment, b.assignment) << "frame " << f;
    pa = a;
    pb = b;
  }
}

TEST(ToleranceAdapter, BatchChunksAreStreamsOfTheirOwnWhateverThePool) {
  const BodyModel m = ThighShank();
  std::mt19937_64 rng(6);
  const std::vector<Scene> scenes = DriftingShank(m, 120, 100, 12.0, rng);
  const int n = scenes[0].num_points();
  std::vector<double> xyz;
  for (const Scene& s : scenes) {
    ASSERT_EQ(s.num_points(), n);
    xyz.insert(xyz.end(), s.xyz.begin(), s.xyz.end());
  }
  LabelerOptions o;
  o.adapt_frames = 20;
  o.adapt_part_factor = 2.0;
  o.use_prior = true;
  o.prior_chunk = 50;
  o.num_threads = 1;
  Labeler one(m, o);
  o.num_threads = 2;
  Labeler two(m, o);
  const std::vector<LabelResult> a = one.LabelBatch(xyz.data(), 120, n);
  const std::vector<LabelResult> b = two.LabelBatch(xyz.data(), 120, n);
  // The same chunks as Label() streams, each from no prior.
  LabelerOptions so = o;
  so.num_threads = 1;
  Labeler stream(m, so);
  LabelResult prior;
  for (int f = 0; f < 120; ++f) {
    const LabelResult r = stream.Label(scenes[f].xyz.data(), n, f % 50 ? &prior : nullptr);
    EXPECT_EQ(a[f].assignment, b[f].assignment) << "frame " << f;
    EXPECT_EQ(a[f].assignment, r.assignment) << "frame " << f;
    prior = r;
  }
  // Offline (both directions) too.
  o.bidirectional = true;
  o.num_threads = 1;
  Labeler off_one(m, o);
  o.num_threads = 2;
  Labeler off_two(m, o);
  const std::vector<LabelResult> c = off_one.LabelBatch(xyz.data(), 120, n);
  const std::vector<LabelResult> d = off_two.LabelBatch(xyz.data(), 120, n);
  for (int f = 0; f < 120; ++f) EXPECT_EQ(c[f].assignment, d[f].assignment) << "frame " << f;
}

TEST(AdaptOptions, CheckNamesTheField) {
  AdaptOptions o;
  EXPECT_TRUE(o.IsValid(nullptr));
  o.adapt_frames = 0.5;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("adapt_frames"), std::string::npos);
  o.adapt_frames = 100;
  o.max_part_factor = 0.9;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_part_factor"), std::string::npos);
  o.max_part_factor = 1.0;
  o.max_link_factor = 11;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_link_factor"), std::string::npos);
  EXPECT_THROW(o.Check(), std::invalid_argument);
  // Through the labeler's options.
  LabelerOptions lo;
  lo.adapt_frames = 50;
  EXPECT_TRUE(lo.IsValid(&why)) << why;
  lo.adapt_frames = -1;
  EXPECT_FALSE(lo.IsValid(&why));
  EXPECT_NE(why.find("adapt_frames"), std::string::npos);
  lo.adapt_frames = 0;
  lo.adapt_part_factor = 0.5;
  EXPECT_FALSE(lo.IsValid(&why));
  EXPECT_NE(why.find("max_part_factor"), std::string::npos);
}

}  // namespace
}  // namespace ptm::label
