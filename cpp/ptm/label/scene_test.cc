// Scenes of several subjects (scene.h): the union's bookkeeping, its errors, and the paper's
// Table 1 objects labeled as a scene of identical subjects.
#include "ptm/label/scene.h"

#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "ptm/label/labeler.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

// A jointed two-part subject with an extra: every kind of index the union must move.
BodyModel TwoParts() {
  BodyModel m;
  m.marker_names = {"A", "B", "C", "D", "E", "F", "X"};
  PartModel p;
  p.name = "upper";
  p.markers = {0, 1, 2};
  p.local_mm = {{0, 0, 0}, {100, 0, 0}, {0, 60, 0}};
  m.parts.push_back(p);
  p.name = "lower";
  p.markers = {3, 4, 5};
  p.local_mm = {{0, 0, 0}, {80, 0, 0}, {0, 0, 50}};
  m.parts.push_back(p);
  LinkModel link;
  link.part_a = 0;
  link.part_b = 1;
  link.bands = {{1, 3, 90, 110}};
  m.links.push_back(link);
  ExtraModel extra;
  extra.marker = 6;
  extra.bands = {{1, 4, 40, 60}};
  m.extras.push_back(extra);
  return m;
}

TEST(Scene, UnionPrefixesEveryNameAndMovesEveryIndex) {
  const SceneModel s = MakeSceneModel({{"alice", TwoParts()}, {"bob", TwoParts()}});
  ASSERT_EQ(s.num_subjects(), 2);
  ASSERT_EQ(s.body.num_markers(), 14);
  ASSERT_EQ(s.body.num_parts(), 4);
  EXPECT_EQ(s.body.marker_names[0], "alice:A");
  EXPECT_EQ(s.body.marker_names[7], "bob:A");
  EXPECT_EQ(s.body.parts[3].name, "bob:lower");
  EXPECT_EQ(s.body.parts[3].markers, (std::vector<int>{10, 11, 12}));
  EXPECT_EQ(s.first_marker, (std::vector<int>{0, 7}));
  EXPECT_EQ(s.first_part, (std::vector<int>{0, 2}));
  EXPECT_EQ(s.marker_subject[6], 0);
  EXPECT_EQ(s.marker_subject[13], 1);
  EXPECT_EQ(s.part_subject, (std::vector<int>{0, 0, 1, 1}));
  ASSERT_EQ(s.body.links.size(), 2u);  // no link between subjects
  EXPECT_EQ(s.body.links[1].part_a, 2);
  EXPECT_EQ(s.body.links[1].part_b, 3);
  EXPECT_EQ(s.body.links[1].bands[0].marker_a, 8);
  EXPECT_EQ(s.body.links[1].bands[0].marker_b, 10);
  ASSERT_EQ(s.body.extras.size(), 2u);
  EXPECT_EQ(s.body.extras[1].marker, 13);
  EXPECT_EQ(s.body.extras[1].bands[0].part, 3);
  EXPECT_EQ(s.body.extras[1].bands[0].marker, 11);
}

TEST(Scene, BadSubjectsAreRefusedByName) {
  EXPECT_THROW(MakeSceneModel({}), std::invalid_argument);
  EXPECT_THROW(MakeSceneModel({{"", TwoParts()}}), std::invalid_argument);
  EXPECT_THROW(MakeSceneModel({{"a:b", TwoParts()}}), std::invalid_argument);
  try {
    MakeSceneModel({{"bob", TwoParts()}, {"bob", TwoParts()}});
    FAIL() << "a repeated subject was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'bob' given twice"), std::string::npos) << e.what();
  }
  BodyModel broken = TwoParts();
  broken.links[0].bands[0].min_mm = 200;  // min > max
  EXPECT_THROW(MakeSceneModel({{"alice", TwoParts()}, {"bob", broken}}), std::invalid_argument);
  EXPECT_EQ(NumberedSubjectNames("wand", 3), (std::vector<std::string>{"wand1", "wand2", "wand3"}));
  EXPECT_EQ(NumberedSubjectNames("wand", 1), (std::vector<std::string>{"wand"}));
  EXPECT_THROW(NumberedSubjectNames("wand", 0), std::invalid_argument);
}

// Table 1: six congruent polyhedra among random markers, now as six subjects of one one-part
// model. One frame cannot tell which object is which, so the test asks that every object's
// points go whole to one subject, each subject to one object, and every vertex to its marker.
TEST(Scene, CongruentObjectsAreLabeledWholeAsInterchangeableSubjects) {
  for (int markers : {4, 6}) {
    for (uint64_t seed = 1; seed <= 5; ++seed) {
      const Table1Case tc = MakeTable1Case(markers, 60, seed);
      BodyModel object;
      for (int v = 0; v < markers; ++v) object.marker_names.push_back("m" + std::to_string(v));
      PartModel part = tc.model.parts[0];
      part.name = "body";
      for (int v = 0; v < markers; ++v) part.markers[v] = v;
      object.parts = {part};
      std::vector<SceneSubject> subjects;
      for (const std::string& name : NumberedSubjectNames("obj", 6)) subjects.push_back({name, object});
      const SceneModel scene = MakeSceneModel(subjects);
      Labeler lab(scene.body, {});
      const LabelResult r = lab.Label(tc.scene.xyz.data(), tc.scene.num_points());
      std::vector<int> subject_of_object(6, -1), object_of_subject(6, -1);
      for (int i = 0; i < tc.scene.num_points(); ++i) {
        const int truth = tc.scene.truth[i], got = r.assignment[i];
        if (truth < 0) {
          EXPECT_EQ(got, -1) << "a random marker was labeled, seed " << seed;
          continue;
        }
        ASSERT_GE(got, 0) << "an object's marker was left unlabeled, seed " << seed;
        const int object_index = truth / markers, subject = scene.marker_subject[got];
        EXPECT_EQ(got - scene.first_marker[subject], truth % markers);
        if (subject_of_object[object_index] < 0) subject_of_object[object_index] = subject;
        if (object_of_subject[subject] < 0) object_of_subject[subject] = object_index;
        EXPECT_EQ(subject_of_object[object_index], subject);
        EXPECT_EQ(object_of_subject[subject], object_index);
      }
    }
  }
}

}  // namespace
}  // namespace ptm::label
