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

const char* DriveProfileName(DriveProfile p) {
  switch (p) {
    case DriveProfile::kCommandValue: return "command_value";
    case DriveProfile::kOrientalAz: return "oriental_az";
    case DriveProfile::kCia402: return "cia402";
  }
  return "?";
}

bool ParseDriveProfile(const std::string& name, DriveProfile* p) {
  for (DriveProfile q : {DriveProfile::kCommandValue, DriveProfile::kOrientalAz, DriveProfile::kCia402}) {
    if (name == DriveProfileName(q)) {
      *p = q;
      return true;
    }
  }
  return false;
}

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
      {"control", &control},                 {"timestamp", &timestamp},
      {"mode", &mode},                       {"trigger", &trigger},
      {"latch_control", &latch_control},     {"latch_status", &latch_status},
      {"latch_position", &latch_position},   {"latch_count", &latch_count}};
  for (const auto& [name, f] : fields) {
    if (!f->Check(name, why)) return false;
  }
  if (!target_position.present()) return Fail(why, "target_position: required");
  if (!actual_position.present()) return Fail(why, "actual_position: required");
  if (!control.present()) return Fail(why, "control: required (enable / disable / home)");
  for (const RegisterField* w : {&target_position, &target_velocity, &control, &mode, &trigger, &latch_control}) {
    if (w->present() && w->table != RegisterTable::kHolding) {
      return Fail(why, "a written field must be a holding register (target_position, "
                       "target_velocity, control, mode, trigger, latch_control)");
    }
  }
  if (latch_control.present() != latch_status.present() ||
      latch_control.present() != latch_position.present()) {
    return Fail(why, "latch_control: the latch needs all of latch_control, latch_status and "
                     "latch_position, or none");
  }
  if (latch_control.present() && profile == DriveProfile::kOrientalAz) {
    return Fail(why, "latch_control: a position latch is implemented for profiles cia402 and "
                     "command_value only (touch probe)");
  }
  if (latch_count.present() && !latch_control.present()) {
    return Fail(why, "latch_count: needs the latch (latch_control, latch_status, latch_position)");
  }
  if (profile == DriveProfile::kCia402) {
    if (!status.present()) return Fail(why, "status: required by profile cia402 (the statusword)");
    if (!mode.present()) return Fail(why, "mode: required by profile cia402 (modes of operation)");
  }
  if (profile == DriveProfile::kOrientalAz) {
    if (!status.present()) return Fail(why, "status: required by profile oriental_az");
    if (!mode.present()) return Fail(why, "mode: required by profile oriental_az (operation type)");
    if (!trigger.present()) return Fail(why, "trigger: required by profile oriental_az");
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
  // CiA 402 commands are the profile's controlword values, not configuration.
  if (profile != DriveProfile::kCia402) {
    const std::pair<const char*, int> values[] = {{"control_disable", control_disable},
                                                  {"control_enable", control_enable},
                                                  {"control_home", control_home}};
    for (const auto& [name, v] : values) {
      if (v < control.MinCounts() || v > control.MaxCounts()) {
        return Fail(why, std::string(name) + ": " + std::to_string(v) +
                             " does not fit the control register");
      }
    }
    if (control_reset != -1 && (control_reset < control.MinCounts() || control_reset > control.MaxCounts())) {
      return Fail(why, "control_reset: " + std::to_string(control_reset) +
                           " does not fit the control register (-1 = none)");
    }
    if (control_disable == control_enable || control_home == control_enable ||
        control_home == control_disable) {
      return Fail(why, "control_enable, control_disable and control_home must differ");
    }
    if (control_reset == control_enable || control_reset == control_disable ||
        control_reset == control_home) {
      return Fail(why, "control_reset must differ from control_enable, control_disable and control_home");
    }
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
  m.control_reset = 3;
  // The position latch with the touch probe's bits (register_map.h), status, position and
  // counter contiguous so that one request reads them.
  m.latch_control = u16(14);
  m.latch_status = u16(15);
  m.latch_position = s32(16, rad_per_count);
  m.latch_count = u16(18);
  return m;
}

namespace {
RegisterField Field(int address, int words, bool is_signed, double scale = 1.0) {
  RegisterField f;
  f.address = address;
  f.num_words = words;
  f.is_signed = is_signed;
  f.scale = scale;
  return f;
}
}  // namespace

// Oriental Motor, AZ Series / Motorized actuators equipped with AZ Series, Function Edition
// (HM-60262E), "Modbus RTU control" register tables; all 32-bit data upper word first at the
// even address (initial "communication word order"):
//   0x005A operation type, 0x005C position [step], 0x005E operating speed [Hz], 0x0066 trigger
//     (direct data operation; trigger 1 = all data, -5 = position update)
//   0x007D driver input command, lower word: NET-IN0..15 = M0 M1 M2 START ZHOME STOP FREE
//     ALM-RST D-SEL0..2 SSTART FW-JOG-P RV-JOG-P FW-POS RV-POS (initial assignment)
//   0x007F driver output status, lower word: NET-OUT0..15 = M0_R M1_R M2_R START_R HOME-END
//     READY INFO ALM-A SYS-BSY AREA0..2 TIM MOVE IN-POS TLC (initial assignment)
//   0x0080 present alarm, 0x00CC feedback position [step], 0x00CE feedback speed [r/min]
// Scaling: 1000 steps per revolution (electronic gear A = B = 1, the initial value).
RegisterMap RegisterMap::OrientalAz() {
  RegisterMap m;
  m.profile = DriveProfile::kOrientalAz;
  const double rad_per_step = 2.0 * M_PI / 1000.0;
  m.mode = Field(0x005A, 2, true);
  m.target_position = Field(0x005C, 2, true, rad_per_step);
  m.target_velocity = Field(0x005E, 2, true, rad_per_step);  // Hz = steps/s
  m.trigger = Field(0x0066, 2, true);
  m.control = Field(0x007D, 1, false);
  m.status = Field(0x007F, 1, false);
  m.alarm = Field(0x0080, 2, false);
  m.actual_position = Field(0x00CC, 2, true, rad_per_step);
  m.actual_velocity = Field(0x00CE, 2, true, 2.0 * M_PI / 60.0);  // r/min
  m.control_enable = 0;        // FREE off: the motor is excited
  m.control_disable = 1 << 6;  // FREE: current off, the motor shaft is free
  m.control_home = 1 << 4;     // ZHOME: high-speed return-to-home (rising edge)
  m.control_reset = 1 << 7;    // ALM-RST (rising edge)
  m.status_homed_bit = 4;      // HOME-END
  m.status_enabled_bit = 5;    // READY
  m.status_alarm_bit = 7;      // ALM-A
  m.status_moving_bit = 13;    // MOVE
  m.min_position_rad = -189.0 * M_PI / 180.0;
  m.max_position_rad = 189.0 * M_PI / 180.0;
  return m;
}

// CiA 402 objects as Schneider Electric Lexium 32 parameters over Modbus TCP (Lexium 32
// product manual, parameter list: the "Modbus" address of each parameter; 32-bit parameters
// take two registers, high word first):
//   DCOMcontrol 6040h -> 6914, DCOMstatus 6041h -> 6916, DCOMopmode 6060h -> 6918,
//   PPp_target 607Ah -> 6940, PPv_target 6081h -> 6942, _p_act 6064h -> 7706,
//   _v_act 606Ch -> 7744, _LastError 603Fh -> 7178. HMmethod 6098h -> 6936 (the homing
//   method, a commissioning parameter: not written by the client).
// Statusword bit 15 (ref_ok) reports a valid reference (homed). Scaling: 16384 user units per
// revolution (ScalePOSdenom / ScalePOSnum initial 16384 / 1), velocities in r/min.
RegisterMap RegisterMap::Cia402Lexium32() {
  RegisterMap m;
  m.profile = DriveProfile::kCia402;
  const double rad_per_count = 2.0 * M_PI / 16384.0;
  m.control = Field(6914, 1, false);
  m.status = Field(6916, 1, false);
  m.mode = Field(6918, 1, true);
  m.target_position = Field(6940, 2, true, rad_per_count);
  m.target_velocity = Field(6942, 2, false, 2.0 * M_PI / 60.0);
  m.alarm = Field(7178, 1, false);
  m.actual_position = Field(7706, 2, true, rad_per_count);
  m.actual_velocity = Field(7744, 2, true, 2.0 * M_PI / 60.0);
  // The profile decodes operation enabled, fault and target reached itself.
  m.status_enabled_bit = 2;
  m.status_alarm_bit = 3;
  m.status_moving_bit = -1;
  m.status_homed_bit = 15;  // ref_ok
  m.min_position_rad = -189.0 * M_PI / 180.0;
  m.max_position_rad = 189.0 * M_PI / 180.0;
  return m;
}

bool RegisterMap::Named(const std::string& name, RegisterMap* map) {
  if (name == "default") {
    *map = Default();
  } else if (name == "oriental_az") {
    *map = OrientalAz();
  } else if (name == "cia402_lexium32") {
    *map = Cia402Lexium32();
  } else {
    return false;
  }
  return true;
}

}  // namespace ptm::hw
