// A scene: several subjects and objects in one volume (issue 28), labeled as one body.
//
// Each subject is its own body model; the scene's body is their union with every marker and part
// name prefixed by the subject ("alice:LASI", "wand2:body") and no link between subjects. The
// Labeler then labels the scene as one body: the whole-body search keeps a point on one marker,
// so a point belongs to at most one subject, and subjects with identical rigid models (the
// paper's congruent polyhedra, Kurihara et al. 2002, Table 1) are interchangeable parts, searched
// once and taken in one order. Which of two identical subjects is which is not in one frame's
// points: the temporal prior keeps it (each subject's parts are tracked from the previous frame).
#pragma once

#include <string>
#include <vector>

#include "ptm/label/body_model.h"

namespace ptm::label {

struct SceneSubject {
  std::string name;  // non-empty, no ':' (it becomes the prefix "name:")
  BodyModel model;
};

struct SceneModel {
  BodyModel body;  // the union, names prefixed; markers and parts subject by subject
  std::vector<std::string> subject_names;
  std::vector<int> marker_subject;  // per body marker: its subject
  std::vector<int> part_subject;  // per body part: its subject
  std::vector<int> first_marker;  // per subject: its first marker in body (then contiguous)
  std::vector<int> first_part;  // per subject: its first part in body (then contiguous)
  int num_subjects() const { return static_cast<int>(subject_names.size()); }
};

// "base1".."baseN" for a model used count times (count >= 1); just "base" for count == 1.
std::vector<std::string> NumberedSubjectNames(const std::string& base, int count);

// The union of the subjects. Throws std::invalid_argument naming the subject when a name is
// empty, repeated or holds ':', when there is no subject, or when a subject's model is invalid.
SceneModel MakeSceneModel(const std::vector<SceneSubject>& subjects);

}  // namespace ptm::label
