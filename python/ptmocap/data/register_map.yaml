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
#   control, status, alarm: raw words, no scaling.
# Optional fields (target_velocity, actual_velocity, alarm, timestamp) may be left out.
register_maps:
  default:
    # Servo command word: writing one of these values.
    control: {address: 0, type: uint16}
    control_values: {disable: 0, enable: 1, home: 2}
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
    # Readings outside this range are treated as faults (encoder glitch, wrong map): the
    # camera's pose becomes unknown until plausible readings return.
    position_range_deg: [-189.0, 189.0]
