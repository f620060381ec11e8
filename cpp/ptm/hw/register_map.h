// The register map of a pan-tilt motor driver: where each quantity lives in the driver's Modbus
// register space, how wide it is, its word order and its scaling to SI units. It is
// configuration (studio YAML `register_maps.<name>`, validated by ptmocap.hw), so a real driver
// is wired by writing its manual's table into the YAML, without code changes.
//
// A field holds counts c (16- or 32-bit, signed or unsigned); its value in SI units is
//   value = c * scale + offset          (rad, rad/s, or ns for the driver's clock)
// and a written value is rounded to the nearest count: c = round((value - offset) / scale).
// 32-bit fields span two consecutive registers [address, address + 1]; word_order says which
// of them holds the high 16 bits (Modbus itself is big-endian within a register).
//
// The same map is implemented by the simulated driver server (sim_driver_server.h), so the
// pipeline talks to the simulated studio exactly as to real drivers.
#pragma once

#include <cstdint>
#include <string>

namespace ptm::hw {

// Which Modbus table a field lives in. Holding registers are read with function 0x03 and
// written with 0x06 / 0x10; input registers are read-only (function 0x04).
enum class RegisterTable { kHolding, kInput };

// Which register of a 32-bit pair holds the high word.
enum class WordOrder { kHighFirst, kLowFirst };

// How the driver is commanded (the addresses stay configuration; the protocol is code):
//   kCommandValue  the control register takes one value per command (control_values below);
//                  a target written while the servo is on is executed at once (the example map).
//   kOrientalAz    Oriental Motor AZ series: the control register is the driver input command
//                  (NET-IN bits: ZHOME 4, FREE 6, ALM-RST 7), ZHOME and ALM-RST act on their
//                  rising edge; targets go through direct data operation: `mode` is the operation
//                  type (1 = absolute positioning) and `trigger` the trigger register, set once
//                  to -5 ("position update") so that each position write starts the move.
//   kCia402        a CiA 402 drive: controlword / statusword state machine (shutdown 0x06,
//                  switch on 0x07, enable operation 0x0F, fault reset bit 7), `mode` is modes of
//                  operation (1 = profile position, 6 = homing), a target is taken on the rising
//                  edge of controlword bit 4 (new set-point); the statusword is decoded by the
//                  profile (operation enabled, fault bit 3, target reached bit 10) and the homed
//                  bit comes from status_bits.homed (vendor specific).
enum class DriveProfile { kCommandValue, kOrientalAz, kCia402 };
const char* DriveProfileName(DriveProfile p);
bool ParseDriveProfile(const std::string& name, DriveProfile* p);

struct RegisterField {
  // PDU address of the (first) register, 0-based; -1 = the driver has no such field.
  int address = -1;
  // 1 (16-bit) or 2 (32-bit).
  int num_words = 1;
  // Two's complement counts.
  bool is_signed = true;
  // Word order of a 32-bit field.
  WordOrder word_order = WordOrder::kHighFirst;
  // Table the field lives in.
  RegisterTable table = RegisterTable::kHolding;
  // SI units per count (rad/count, rad/s per count, ns per count), non-zero.
  double scale = 1.0;
  // SI value at zero counts.
  double offset = 0.0;

  bool present() const { return address >= 0; }
  // Largest and smallest representable counts.
  int64_t MinCounts() const;
  int64_t MaxCounts() const;
  // Counts of a value; false (counts untouched) if it does not fit the field.
  bool ToCounts(double value, int64_t* counts) const;
  double FromCounts(int64_t counts) const { return static_cast<double>(counts) * scale + offset; }
  // Register words <-> counts (num_words words, in the field's word order).
  void EncodeCounts(int64_t counts, uint16_t* words) const;
  int64_t DecodeCounts(const uint16_t* words) const;

  bool Check(const std::string& name, std::string* why) const;
};

struct RegisterMap {
  DriveProfile profile = DriveProfile::kCommandValue;
  // Target position (write), rad.
  RegisterField target_position;
  // Target (profile) velocity (write, optional), rad/s.
  RegisterField target_velocity;
  // Actual (encoder) position (read), rad.
  RegisterField actual_position;
  // Actual velocity (read, optional), rad/s.
  RegisterField actual_velocity;
  // Status word (read), bit flags below.
  RegisterField status;
  // Alarm code (read, optional); 0 = no alarm.
  RegisterField alarm;
  // Control word (write): one of the command values below.
  RegisterField control;
  // The driver's own clock latched with the position (read, optional), ns per count in scale.
  RegisterField timestamp;
  // Operating mode (write): CiA 402 modes of operation, AZ direct data operation type. Raw.
  RegisterField mode;
  // AZ direct data operation trigger (write). Raw, 32-bit signed.
  RegisterField trigger;
  // Position latch (optional, all three or none): the encoder value the driver captures on the
  // edge of a digital input wired to the camera's trigger or strobe. CiA 402 touch probe 1:
  // latch_control = 60B8h touch probe function (write), latch_status = 60B9h touch probe status
  // (read; bit 1 = positive edge value stored), latch_position = 60BAh touch probe 1 positive
  // edge position (read, position scaling). Profiles cia402 and command_value (the example map
  // gives them the touch probe's bits); the AZ has no latch.
  RegisterField latch_control;
  RegisterField latch_status;
  RegisterField latch_position;
  // Touch probe 1 positive edge counter (60D5h, read, optional, raw): edges captured since the
  // probe was switched on, wrapping with its width. It matches a latched value to its trigger
  // (the frame), so the studio uses a latch only with it.
  RegisterField latch_count;
  bool has_latch() const { return latch_control.present(); }

  // Control word values.
  int control_disable = 0;  // servo off
  int control_enable = 1;   // servo on
  int control_home = 2;     // start homing (servo on, move to the home position)
  int control_reset = -1;   // reset an alarm whose cause is gone (-1: the driver has none)

  // Status word bits (0..15; -1 = not reported).
  int status_enabled_bit = 0;  // servo on
  int status_homed_bit = 1;    // homing done
  int status_moving_bit = 2;   // in motion
  int status_alarm_bit = 3;    // alarm active

  // Plausible range of actual_position, rad: a reading outside is a fault (encoder glitch,
  // wrong map), the pose is then unknown.
  double min_position_rad = -3.3;
  double max_position_rad = 3.3;

  bool Check(std::string* why = nullptr) const;
  // A documented default (the one in python/ptmocap/data/register_map.yaml): 32-bit signed
  // positions of 2^17 counts per revolution, high word first, holding registers from 0, with a
  // position latch and its edge counter (touch probe bits, registers 14..18).
  static RegisterMap Default();
  // Oriental Motor AZ series, Modbus RTU (AZD-xD) or through a network converter, initial
  // parameters (1000 steps per revolution, upper word first). See register_map.cc.
  static RegisterMap OrientalAz();
  // A CiA 402 drive over Modbus TCP with the object-to-register mapping of Schneider Electric
  // Lexium 32 (Modbus address of each CiA 402 object's parameter). See register_map.cc.
  static RegisterMap Cia402Lexium32();
  // "default", "oriental_az", "cia402_lexium32"; false if unknown.
  static bool Named(const std::string& name, RegisterMap* map);
};

}  // namespace ptm::hw
