# ptmocap example register map of a pan-tilt motor driver (Modbus TCP or RTU).
#
# A studio YAML names a map per camera (cameras[i].driver.register_map) and may define its own
# maps under a top-level `register_maps:` section with exactly this layout; the name `default`
# falls back to this file when the studio YAML does not define it. The simulated drivers
# (ptmocap.hw.SimDrivers) implement whatever map the camera names, so a map can be tried
# against the simulator before it meets the real driver.
#
# Addresses are Modbus PDU addresses, 0-based: a manual's "holding register 40001" is address 0
# (and "input register 30001" is address 0 with table: input). Each axis (pan, tilt) is its own
# unit id on the link (cameras[i].driver.pan_unit / tilt_unit) with the same map.
#
# Every field:
#   address       first register (0..65535)                                       [required]
#   type          int16 | uint16 | int32 | uint32 (32-bit = two registers)         [required]
#   word_order    high_first | low_first: which register of a 32-bit pair holds the high word
#                 (Modbus is big-endian inside a register; drivers differ on the pair) [high_first]
#   table         holding (read 0x03, write 0x06/0x10) | input (read-only, 0x04)  [holding]
# and its scaling to physical units (value = counts * scale + offset):
#   positions     counts_per_rev (encoder counts per turn) or deg_per_count; offset_deg
#   velocities    deg_s_per_count; offset_deg_s
#   timestamp     ns_per_count (the driver's own clock latched with the position; wraps with
#                 its register width)
#   control, status, alarm, mode, trigger, latch_control, latch_status, latch_count: raw words.
#   latch_position: positions' scaling.
# Optional fields (target_velocity, actual_velocity, alarm, timestamp, mode, trigger, and the
# position latch latch_control / latch_status / latch_position, all three or none, profiles
# cia402 and command_value: the touch probe objects 60B8h / 60B9h / 60BAh, with its edge counter
# latch_count, 60D5h, which the studio needs to use the latch) may be left out.
#
# profile says how the driver is commanded (the protocol is code, the addresses are here):
#   command_value  [default] control takes one value per command (control_values); a target
#                  written while the servo is on runs at once.
#   oriental_az    Oriental Motor AZ: control is the driver input command (NET-IN bits; the
#                  control_values are its bit masks, home and reset act on their rising edge),
#                  targets by direct data operation: mode = operation type, trigger = trigger
#                  register (both required).
#   cia402         CiA 402 state machine on control (controlword) / status (statusword), mode =
#                  modes of operation (required); control_values are not used; status_bits.homed
#                  names the vendor's "homed" bit.
# The packaged maps below: `default` (the documented example), `oriental_az` and
# `cia402_lexium32` (real drivers; the addresses and their manuals are in docs/hardware.md).
register_maps:
  default:
    # Servo command word: writing one of these values.
    control: {address: 0, type: uint16}
    control_values: {disable: 0, enable: 1, home: 2, reset: 3}
    # Status word and the meaning of its bits (0..15; leave a bit out if not reported).
    status: {address: 1, type: uint16}
    status_bits: {enabled: 0, homed: 1, moving: 2, alarm: 3}
    # Alarm code, 0 = none.
    alarm: {address: 2, type: uint16}
    # Target and actual position: 17-bit absolute encoder (131072 counts per turn).
    target_position: {address: 4, type: int32, word_order: high_first, counts_per_rev: 131072}
    target_velocity: {address: 6, type: int32, word_order: high_first, deg_s_per_count: 0.01}
    actual_position: {address: 8, type: int32, word_order: high_first, counts_per_rev: 131072}
    actual_velocity: {address: 10, type: int32, word_order: high_first, deg_s_per_count: 0.01}
    # The driver's microsecond clock, latched with the position.
    timestamp: {address: 12, type: uint32, word_order: high_first, ns_per_count: 1000}
    # Position latch on the camera's strobe input, with the touch probe's bits (60B8h / 60B9h /
    # 60BAh / 60D5h): control, status, the position captured on the edge, edges counted.
    latch_control: {address: 14, type: uint16}
    latch_status: {address: 15, type: uint16}
    latch_position: {address: 16, type: int32, word_order: high_first, counts_per_rev: 131072}
    latch_count: {address: 18, type: uint16}
    # Readings outside this range are treated as faults (encoder glitch, wrong map): the
    # camera's pose becomes unknown until plausible readings return.
    position_range_deg: [-189.0, 189.0]

  # Oriental Motor AZ series over Modbus RTU (or TCP through a network converter), initial
  # parameters: 1000 steps per revolution (electronic gear A = B = 1), upper word first.
  # Source: AZ Series Function Edition (HM-60262E), Modbus RTU register tables.
  oriental_az:
    profile: oriental_az
    mode: {address: 0x005A, type: int32}                              # direct data: operation type
    target_position: {address: 0x005C, type: int32, counts_per_rev: 1000}   # position [step]
    target_velocity: {address: 0x005E, type: int32, deg_s_per_count: 0.36}  # speed [Hz = step/s]
    trigger: {address: 0x0066, type: int32}                           # direct data: trigger
    control: {address: 0x007D, type: uint16}                          # driver input command (lower)
    control_values: {enable: 0, disable: 0x40, home: 0x10, reset: 0x80}     # -, FREE, ZHOME, ALM-RST
    status: {address: 0x007F, type: uint16}                           # driver output status (lower)
    status_bits: {homed: 4, enabled: 5, alarm: 7, moving: 13}         # HOME-END READY ALM-A MOVE
    alarm: {address: 0x0080, type: uint32}                            # present alarm
    actual_position: {address: 0x00CC, type: int32, counts_per_rev: 1000}   # feedback position
    actual_velocity: {address: 0x00CE, type: int32, deg_s_per_count: 6.0}   # feedback speed [r/min]
    position_range_deg: [-189.0, 189.0]

  # A CiA 402 drive over Modbus TCP with Schneider Electric Lexium 32's mapping of the CiA 402
  # objects to Modbus addresses (Lexium 32 product manual, parameter list), 16384 user units
  # per revolution (initial position scaling), velocities in r/min.
  cia402_lexium32:
    profile: cia402
    control: {address: 6914, type: uint16}                            # DCOMcontrol  6040h
    status: {address: 6916, type: uint16}                             # DCOMstatus   6041h
    status_bits: {enabled: 2, alarm: 3, homed: 15}                    # 15 = ref_ok
    mode: {address: 6918, type: int16}                                # DCOMopmode   6060h
    target_position: {address: 6940, type: int32, counts_per_rev: 16384}    # PPp_target 607Ah
    target_velocity: {address: 6942, type: uint32, deg_s_per_count: 6.0}    # PPv_target 6081h
    alarm: {address: 7178, type: uint16}                              # _LastError   603Fh
    actual_position: {address: 7706, type: int32, counts_per_rev: 16384}    # _p_act     6064h
    actual_velocity: {address: 7744, type: int32, deg_s_per_count: 6.0}     # _v_act     606Ch
    position_range_deg: [-189.0, 189.0]
