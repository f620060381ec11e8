#include "ptm/hw/register_map.h"

#include <cmath>
#include <sstream>

namespace ptm::hw {

namespace {
bool Fail(std::string* why, const std::string& msg) {
  if (why) *why = msg;
  return false;
}
}  // namespace

int64_t RegisterField::MinCounts() const {
  if (!is_signed) return 0;
  return num_words == 2 ? INT32_MIN : INT16_MIN;
}

int64_t RegisterField::MaxCounts() const {
  if (num_words == 2) return is_signed ? INT32_MAX : UINT32_MAX;
  return is_signed ? INT16_MAX : UINT16_MAX;
}

bool RegisterField::ToCounts(double value, int64_t* counts) const {
  if (!std::isfinite(value)) return false;
  const double c = std::round((value - offset) / scale);
  if (!(c >= static_cast<double>(MinCounts()) && c <= static_cast<double>(MaxCounts()))) {
    return false;
  }
  *counts = static_cast<int64_t>(c);
  return true;
}

void RegisterField::EncodeCounts(int64_t counts, uint16_t* words) const {
  if (num_words == 1) {
    words[0] = static_cast<uint16_t>(counts & 0xFFFF);
    return;
  }
  const uint32_t u = static_cast<uint32_t>(counts & 0xFFFFFFFFll);
  const uint16_t hi = static_cast<uint16_t>(u >> 16), lo = static_cast<uint16_t>(u & 0xFFFF);
  if (word_order == WordOrder::kHighFirst) {
    words[0] = hi;
    words[1] = lo;
  } else {
    words[0] = lo;
    words[1] = hi;
  }
}

int64_t RegisterField::DecodeCounts(const uint16_t* words) const {
  if (num_words == 1) {
    return is_signed ? static_cast<int64_t>(static_cast<int16_t>(words[0]))
                     : static_cast<int64_t>(words[0]);
  }
  const uint16_t hi = word_order == WordOrder::kHighFirst ? words[0] : words[1];
  const uint16_t lo = word_order == WordOrder::kHighFirst ? words[1] : words[0];
  const uint32_t u = (static_cast<uint32_t>(hi) << 16) | lo;
  return is_signed ? static_cast<int64_t>(static_cast<int32_t>(u)) : static_cast<int64_t>(u);
}

bool RegisterField::Check(const std::string& name, std::string* why) const {
  if (!present()) return true;
  if (address > 65535 - (num_words - 1)) {
    return Fail(why, name + ".address: " + std::to_string(address) + " is outside 0..65535");
  }
  if (num_words != 1 && num_words != 2) {
    return Fail(why, name + ".num_words: must be 1 (16-bit) or 2 (32-bit), got " +
                         std::to_string(num_words));
  }
  if (!std::isfinite(scale) || scale == 0.0) {
    std::ostringstream s;
    s << name << ".scale: must be finite and non-zero, got " << scale;
    return Fail(why, s.str());
  }
  if (!std::isfinite(offset)) return Fail(why, name + ".offset: must be finite");
  return true;
}

bool RegisterMap::Check(std::string* why) const {
  const std::pair<const char*, const RegisterField*> fields[] = {
      {"target_position", &target_position}, {"target_velocity", &target_velocity},
      {"actual_position", &actual_position}, {"actual_velocity", &actual_velocity},
      {"status", &status},                   {"alarm", &alarm},
      {"control", &control},                 {"timestamp", &timestamp}};
  for (const auto& [name, f] : fields) {
    if (!f->Check(name, why)) return false;
  }
  if (!target_position.present()) return Fail(why, "target_position: required");
  if (!actual_position.present()) return Fail(why, "actual_position: required");
  if (!control.present()) return Fail(why, "control: required (enable / disable / home)");
  for (const RegisterField* w : {&target_position, &target_velocity, &control}) {
    if (w->present() && w->table != RegisterTable::kHolding) {
      return Fail(why, "a written field must be a holding register (target_position, "
                       "target_velocity, control)");
    }
  }
  // No two fields of one table may overlap.
  for (size_t i = 0; i < std::size(fields); ++i) {
    for (size_t j = i + 1; j < std::size(fields); ++j) {
      const RegisterField& a = *fields[i].second;
      const RegisterField& b = *fields[j].second;
      if (!a.present() || !b.present() || a.table != b.table) continue;
      if (a.address < b.address + b.num_words && b.address < a.address + a.num_words) {
        return Fail(why, std::string(fields[j].first) + ".address: overlaps " + fields[i].first +
                             " (register " + std::to_string(b.address) + ")");
      }
    }
  }
  const std::pair<const char*, int> bits[] = {{"status_enabled_bit", status_enabled_bit},
                                              {"status_homed_bit", status_homed_bit},
                                              {"status_moving_bit", status_moving_bit},
                                              {"status_alarm_bit", status_alarm_bit}};
  for (const auto& [name, b] : bits) {
    if (b < -1 || b > 15) {
      return Fail(why, std::string(name) + ": must be -1 or 0..15, got " + std::to_string(b));
    }
  }
  const std::pair<const char*, int> values[] = {{"control_disable", control_disable},
                                                {"control_enable", control_enable},
                                                {"control_home", control_home}};
  for (const auto& [name, v] : values) {
    if (v < control.MinCounts() || v > control.MaxCounts()) {
      return Fail(why, std::string(name) + ": " + std::to_string(v) +
                           " does not fit the control register");
    }
  }
  if (control_disable == control_enable || control_home == control_enable ||
      control_home == control_disable) {
    return Fail(why, "control_enable, control_disable and control_home must differ");
  }
  if (!(min_position_rad < max_position_rad)) {
    return Fail(why, "min_position_rad: must be < max_position_rad");
  }
  return true;
}

RegisterMap RegisterMap::Default() {
  RegisterMap m;
  const double rad_per_count = 2.0 * M_PI / (1 << 17);
  auto u16 = [](int address) {
    RegisterField f;
    f.address = address;
    f.is_signed = false;
    return f;
  };
  auto s32 = [](int address, double scale) {
    RegisterField f;
    f.address = address;
    f.num_words = 2;
    f.scale = scale;
    return f;
  };
  m.control = u16(0);
  m.status = u16(1);
  m.alarm = u16(2);
  m.target_position = s32(4, rad_per_count);
  m.target_velocity = s32(6, 1e-4);
  m.actual_position = s32(8, rad_per_count);
  m.actual_velocity = s32(10, 1e-4);
  m.timestamp = s32(12, 1000.0);  // driver clock in us
  m.timestamp.is_signed = false;
  return m;
}

}  // namespace ptm::hw
