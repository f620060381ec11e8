#include "ptm/label/scene.h"

#include <set>
#include <stdexcept>

namespace ptm::label {

std::vector<std::string> NumberedSubjectNames(const std::string& base, int count) {
  if (count < 1) throw std::invalid_argument("subject " + base + ": count must be >= 1, got " + std::to_string(count));
  if (count == 1) return {base};
  std::vector<std::string> names;
  for (int k = 1; k <= count; ++k) names.push_back(base + std::to_string(k));
  return names;
}

SceneModel MakeSceneModel(const std::vector<SceneSubject>& subjects) {
  if (subjects.empty()) throw std::invalid_argument("scene: no subject");
  SceneModel scene;
  std::set<std::string> seen;
  for (int s = 0; s < static_cast<int>(subjects.size()); ++s) {
    const SceneSubject& sub = subjects[s];
    if (sub.name.empty()) throw std::invalid_argument("scene: subject " + std::to_string(s + 1) + " has no name");
    if (sub.name.find(':') != std::string::npos)
      throw std::invalid_argument("scene: subject name '" + sub.name + "' holds ':' (it becomes the prefix)");
    if (!seen.insert(sub.name).second) throw std::invalid_argument("scene: subject '" + sub.name + "' given twice");
    std::string why;
    if (!sub.model.IsValid(&why)) throw std::invalid_argument("scene: subject '" + sub.name + "': " + why);
    if (s > 0 && sub.model.up != subjects[0].model.up)
      throw std::invalid_argument("scene: subject '" + sub.name + "' has another up direction than '" +
                                  subjects[0].name + "'");
    const int m0 = scene.body.num_markers(), p0 = scene.body.num_parts();
    const std::string prefix = sub.name + ":";
    scene.subject_names.push_back(sub.name);
    scene.first_marker.push_back(m0);
    scene.first_part.push_back(p0);
    for (const std::string& m : sub.model.marker_names) {
      scene.body.marker_names.push_back(prefix + m);
      scene.marker_subject.push_back(s);
    }
    for (PartModel part : sub.model.parts) {
      part.name = prefix + part.name;
      for (int& m : part.markers) m += m0;
      scene.body.parts.push_back(std::move(part));
      scene.part_subject.push_back(s);
    }
    for (LinkModel link : sub.model.links) {
      link.part_a += p0;
      link.part_b += p0;
      for (LinkBand& b : link.bands) {
        b.marker_a += m0;
        b.marker_b += m0;
      }
      scene.body.links.push_back(std::move(link));
    }
    for (ExtraModel extra : sub.model.extras) {
      extra.marker += m0;
      for (ExtraBand& b : extra.bands) {
        b.part += p0;
        b.marker += m0;
      }
      scene.body.extras.push_back(std::move(extra));
    }
  }
  scene.body.up = subjects[0].model.up;
  scene.body.Check();
  return scene;
}

}  // namespace ptm::label
