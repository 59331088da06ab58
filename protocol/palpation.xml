<?xml version="1.0"?>
<!--
  palpation.xml: the palp MAVLink 2 dialect. The ONLY place a palp message is defined.

  Everything else is generated from this file (python -m palp_tools.gen_protocol):
    protocol/palp_protocol/generated/palpation.py   host codec (pymavlink mavgen, Python3, wire 2.0)
    firmware/palp_fw/codec.py                      firmware codec (MicroPython, allocation-free)
    C headers                                      (mavgen C; generated on demand with - -c OUTDIR)
  The generated files are committed; tests/protocol/test_proto_generated.py fails when they
  are stale. Edit this file, then regenerate, then commit both.

  Two planes (protocol/README.md is the wire spec):
    * real-time plane, ids 44000..44099: the MAVLink-2 *payload* only (size-ordered, little-endian,
      trailing zeros truncated) in ONE CAN frame; the CAN identifier names message and node.
    * control plane, ids 44100..44199: full MAVLink 2 packets (CRC_EXTRA, optional signature),
      segmented over CAN frames with a DroneCAN-style tail byte.
  No dialect that ships with pymavlink uses 44000..44199, so a tool built on all.xml cannot
  misread a palp frame as another dialect's message (tests/protocol/test_proto_ids.py checks).

  Scalings: all real-time quantities are fixed point. Units pass mavgen's - -strict-units: where
  MAVLink has the unit, a field carries it (units, and multiplier="1E-2" for hundredths: 0.01
  mm/s, 0.01 kPa); where MAVLink's list has none (um, mN, 0.1 N*mm, 0.1 N/m, 0.01 N*s/m, a Q14
  fraction), the field has no units attribute and its name ends in the unit (_um, _mn, _dnmm,
  _dn_m, _cn_s_m, _q14), so the scaling is still in CRC_EXTRA (base fields) and the schema hash
  (all fields). SETPOINT6.ref's unit depends on the mode (um or offset-binary mN).
-->
<mavlink>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="PALP_MODE">
      <description>What the board's per-link loops track. Carried in SETPOINT6.mode and in the high nibble of link_mode on classic CAN.</description>
      <entry value="0" name="PALP_MODE_IDLE">
        <description>Valves to the vent position: both chambers exhausted, no force. The safe state.</description>
      </entry>
      <entry value="1" name="PALP_MODE_HOLD">
        <description>Hold the link lengths measured when HOLD was entered; ref is ignored.</description>
      </entry>
      <entry value="2" name="PALP_MODE_FORCE">
        <description>Track a per-link force set-point: ref is the force in offset binary (F_mN = ref - 32768), force_ff is ignored.</description>
      </entry>
      <entry value="3" name="PALP_MODE_POSITION">
        <description>Default. Track link reference ref (um) with velocity feed-forward (vel, 0.01 mm/s) and force feed-forward (force_ff, mN).</description>
      </entry>
    </enum>
    <enum name="PALP_SP_FLAG" bitmask="true">
      <description>Set-point flags (SETPOINT6.flags).</description>
      <entry value="1" name="PALP_SP_FLAG_CLAMPED">
        <description>The host clamped at least one value of this set-point to the physical range.</description>
      </entry>
      <entry value="2" name="PALP_SP_FLAG_RESYNC">
        <description>The host restarted its sequence counter: the board must not count a sequence gap for this frame.</description>
      </entry>
    </enum>
    <enum name="PALP_STATUS" bitmask="true">
      <description>Board status bits (TELEMETRY6.status, PALP_BOARD_STATUS.status, PALP_HEARTBEAT.status).</description>
      <entry value="1" name="PALP_STATUS_ARMED">
        <description>Armed: the loops drive the valves.</description>
      </entry>
      <entry value="2" name="PALP_STATUS_FAULT_LATCHED">
        <description>A fault is latched; only PALP_CMD_CLEAR_FAULT releases it. Valves are vented.</description>
      </entry>
      <entry value="4" name="PALP_STATUS_WATCHDOG">
        <description>The set-point watchdog expired (no valid set-point within its period). Latched with FAULT_LATCHED.</description>
      </entry>
      <entry value="8" name="PALP_STATUS_PRESSURE_LIMIT">
        <description>A chamber pressure is at or beyond its limit.</description>
      </entry>
      <entry value="16" name="PALP_STATUS_POSITION_LIMIT">
        <description>A link is inside its soft margin of the stroke ends.</description>
      </entry>
      <entry value="32" name="PALP_STATUS_SENSOR_FAULT">
        <description>An encoder or pressure reading is implausible (out of range or stuck).</description>
      </entry>
      <entry value="64" name="PALP_STATUS_SUPPLY_LOSS">
        <description>Supply pressure lost: chambers cannot be pressurised.</description>
      </entry>
      <entry value="128" name="PALP_STATUS_FT_PRESENT">
        <description>An F/T sensor is fitted; TELEMETRY6 carries the wrench extension.</description>
      </entry>
      <entry value="256" name="PALP_STATUS_SETPOINT_LATE">
        <description>At least one tick since the last telemetry ran without a new set-point (counted, never queued).</description>
      </entry>
      <entry value="512" name="PALP_STATUS_SETPOINT_MISSING">
        <description>No set-point has been received since arming.</description>
      </entry>
      <entry value="1024" name="PALP_STATUS_SETPOINT_CLAMPED">
        <description>The board clamped the last set-point to its limits (it is not obeyed as sent).</description>
      </entry>
      <entry value="2048" name="PALP_STATUS_SIGNING_ACTIVE">
        <description>A signing key is provisioned: state-changing control-plane messages must be signed.</description>
      </entry>
      <entry value="4096" name="PALP_STATUS_SETPOINT_REJECTED">
        <description>A set-point frame was rejected (bad length, bad mode, sequence out of order) since the last telemetry.</description>
      </entry>
      <entry value="8192" name="PALP_STATUS_CALIBRATING">
        <description>A TARE or CALIBRATE is running.</description>
      </entry>
    </enum>
    <enum name="PALP_STATE">
      <description>Board state machine (PALP_HEARTBEAT.state).</description>
      <entry value="0" name="PALP_STATE_BOOT">
        <description>Starting up; not accepting set-points.</description>
      </entry>
      <entry value="1" name="PALP_STATE_DISARMED">
        <description>Valves vented, waiting for ARM.</description>
      </entry>
      <entry value="2" name="PALP_STATE_ARMED">
        <description>Loops running on the newest set-point.</description>
      </entry>
      <entry value="3" name="PALP_STATE_FAULT">
        <description>Fault latched, valves vented; needs CLEAR_FAULT.</description>
      </entry>
      <entry value="4" name="PALP_STATE_CALIBRATING">
        <description>TARE or CALIBRATE in progress.</description>
      </entry>
    </enum>
    <enum name="PALP_CMD">
      <description>Commands (PALP_COMMAND.command). All but REQUEST_VERSION, DISARM and PING change state and must be signed once a key is provisioned; DISARM is accepted unsigned because it can only make the rig safer.</description>
      <entry value="1" name="PALP_CMD_ARM">
        <description>Arm. Refused while a fault is latched (FAULT_ACTIVE).</description>
      </entry>
      <entry value="2" name="PALP_CMD_DISARM">
        <description>Disarm: vent the valves.</description>
      </entry>
      <entry value="3" name="PALP_CMD_CLEAR_FAULT">
        <description>Release a latched fault (the board stays disarmed).</description>
      </entry>
      <entry value="4" name="PALP_CMD_TARE">
        <description>Zero the pressure and F/T offsets (disarmed only). param1: samples to average (0 = board default).</description>
      </entry>
      <entry value="5" name="PALP_CMD_CALIBRATE">
        <description>Run the stroke calibration (disarmed only). param1: link index 0..5, or -1 for all.</description>
      </entry>
      <entry value="6" name="PALP_CMD_SET_MODE">
        <description>Set the default mode used until the next set-point. param1: PALP_MODE.</description>
      </entry>
      <entry value="7" name="PALP_CMD_REQUEST_VERSION">
        <description>Ask the board to send PALP_VERSION.</description>
      </entry>
      <entry value="8" name="PALP_CMD_REBOOT">
        <description>Reboot the board (disarmed only).</description>
      </entry>
      <entry value="9" name="PALP_CMD_SAVE_PARAMS">
        <description>Persist the current parameters.</description>
      </entry>
      <entry value="10" name="PALP_CMD_PING">
        <description>No-op that is acknowledged: measures control-plane round trip.</description>
      </entry>
      <entry value="11" name="PALP_CMD_SETUP_SIGNING">
        <description>Not sent as a command: the command field of the PALP_COMMAND_ACK that answers PALP_SETUP_SIGNING.</description>
      </entry>
    </enum>
    <enum name="PALP_RESULT">
      <description>Outcome of a command or parameter operation.</description>
      <entry value="0" name="PALP_RESULT_ACCEPTED">
        <description>Done (or started, for TARE/CALIBRATE: completion is a second ack).</description>
      </entry>
      <entry value="1" name="PALP_RESULT_REFUSED">
        <description>Not possible in the current state (e.g. CALIBRATE while armed).</description>
      </entry>
      <entry value="2" name="PALP_RESULT_UNSIGNED">
        <description>A key is provisioned and the message was not signed.</description>
      </entry>
      <entry value="3" name="PALP_RESULT_BAD_SIGNATURE">
        <description>The signature did not verify, or its timestamp was not newer than the last one on that link.</description>
      </entry>
      <entry value="4" name="PALP_RESULT_FAULT_ACTIVE">
        <description>A fault is latched; clear it first.</description>
      </entry>
      <entry value="5" name="PALP_RESULT_UNKNOWN">
        <description>Unknown command, or unknown parameter name or index.</description>
      </entry>
      <entry value="6" name="PALP_RESULT_BAD_VALUE">
        <description>A parameter or command argument is out of its range.</description>
      </entry>
      <entry value="7" name="PALP_RESULT_IN_PROGRESS">
        <description>Accepted and running; a final ack follows.</description>
      </entry>
      <entry value="8" name="PALP_RESULT_VERSION_MISMATCH">
        <description>ARM refused: the command's protocol_version and schema_hash are not the board's. The board sends its PALP_VERSION just before this ack; result_param is the board's protocol version.</description>
      </entry>
    </enum>
    <enum name="PALP_FAULT_CODE">
      <description>Why a fault latched (PALP_FAULT.code).</description>
      <entry value="0" name="PALP_FAULT_NONE">
        <description>No fault (sent in reply to a fault query when none is latched).</description>
      </entry>
      <entry value="1" name="PALP_FAULT_WATCHDOG">
        <description>No valid set-point within the watchdog period. value: ms since the last valid one.</description>
      </entry>
      <entry value="2" name="PALP_FAULT_PRESSURE_LIMIT">
        <description>A chamber exceeded its pressure limit. value: kPa.</description>
      </entry>
      <entry value="3" name="PALP_FAULT_POSITION_LIMIT">
        <description>A link hit a stroke end while armed. value: mm.</description>
      </entry>
      <entry value="4" name="PALP_FAULT_SENSOR">
        <description>Implausible encoder or pressure reading. value: the raw count.</description>
      </entry>
      <entry value="5" name="PALP_FAULT_SUPPLY_LOSS">
        <description>Supply pressure lost. value: kPa.</description>
      </entry>
      <entry value="6" name="PALP_FAULT_OVERRUN">
        <description>The control tick overran its period. value: us.</description>
      </entry>
      <entry value="7" name="PALP_FAULT_CAN">
        <description>CAN controller error (bus-off, overflow). value: controller error code.</description>
      </entry>
      <entry value="8" name="PALP_FAULT_CALIBRATION">
        <description>TARE or CALIBRATE failed. value: link or channel index.</description>
      </entry>
      <entry value="9" name="PALP_FAULT_INTERNAL">
        <description>Firmware exception caught by the main loop. text: its message.</description>
      </entry>
    </enum>
    <enum name="PALP_PARAM_TYPE">
      <description>How PALP_PARAM_VALUE.value is to be read.</description>
      <entry value="1" name="PALP_PARAM_TYPE_REAL32">
        <description>value is the parameter itself.</description>
      </entry>
      <entry value="2" name="PALP_PARAM_TYPE_INT32">
        <description>value holds an integer, exact up to 2^24.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <!-- ================================================================ real-time, CAN FD -->
    <message id="44000" name="SETPOINT6">
      <description>Real-time, host to board, CAN FD: the set-point for all six links. Header-less payload in one frame: 56 B (DLC 64) with a soft direction, zero-truncated to 40 B (DLC 48) without one. Only valid set-points feed the watchdog.</description>
      <field type="uint16_t" name="seq">Set-point sequence number, +1 per frame, wraps at 65536.</field>
      <field type="uint16_t[6]" name="ref">Per-link reference, its unit set by mode. POSITION/HOLD: link displacement l_ref, 0..50000 um (0.001 mm). FORCE: force set-point in offset binary, F = (ref - 32768) mN.</field>
      <field type="int16_t[6]" name="vel" units="mm/s" multiplier="1E-2">Per-link velocity feed-forward dl/dt, 0.01 mm/s (+-327.67 mm/s).</field>
      <field type="int16_t[6]" name="force_ff_mn">Per-link force feed-forward in mN, positive pushes the leg longer (+-32.767 N).</field>
      <field type="uint8_t" name="mode" enum="PALP_MODE">Mode for all six links.</field>
      <field type="uint8_t" name="flags" enum="PALP_SP_FLAG" display="bitmask">Set-point flags.</field>
      <extensions/>
      <field type="int16_t[6]" name="soft_dir_q14">POSITION only: the soft direction u in link space, a unit vector in Q14 (16384 = 1.0). Along u the board's position servo has stiffness k_soft_dn_m and damping d_soft_cn_s_m and no integral action; across u it keeps its own gains. All zero (and truncated away): no soft direction, the servo as without this extension. Otherwise sum(u_i^2) must be within 1 % of 2^28, else the frame is rejected. HOLD, FORCE and IDLE ignore it.</field>
      <field type="uint16_t" name="k_soft_dn_m">Link-space stiffness along soft_dir_q14 in 0.1 N/m (1E-4 N/mm = 1E-4 mN/um), 0..6.5535 N/mm.</field>
      <field type="uint16_t" name="d_soft_cn_s_m">Link-space damping along soft_dir_q14 in 0.01 N*s/m (1E-5 N*s/mm), 0..0.65535 N*s/mm.</field>
    </message>
    <message id="44001" name="TELEMETRY6">
      <description>Real-time, board to host, CAN FD: the state of all six links, sent once per host period. 47 B (DLC 48) without the wrench, 59 B (DLC 64) with it.</description>
      <field type="uint32_t" name="t_us" units="us">Board time of the sample, microseconds modulo 2^30 (MicroPython's ticks_us period): the host unwraps.</field>
      <field type="uint16_t" name="seq">Telemetry sequence number, +1 per frame, wraps at 65536.</field>
      <field type="uint16_t" name="setpoint_seq">seq of the last set-point the board applied.</field>
      <field type="uint16_t" name="status" enum="PALP_STATUS" display="bitmask">Board status bits.</field>
      <field type="uint16_t[6]" name="link_um">Measured link displacement l in um (0.001 mm), 0 = fully retracted.</field>
      <field type="uint16_t[6]" name="p1" units="kPa" multiplier="1E-2">Head-side chamber pressure, gauge, 0.01 kPa (0..655.35 kPa).</field>
      <field type="uint16_t[6]" name="p2" units="kPa" multiplier="1E-2">Rod-side chamber pressure, gauge, 0.01 kPa.</field>
      <field type="uint8_t" name="mode" enum="PALP_MODE">Mode the board is running.</field>
      <extensions/>
      <field type="int16_t[3]" name="force_mn">F/T sensor force when PALP_STATUS_FT_PRESENT: Fx, Fy, Fz in mN, sensor frame. All zero (and truncated away) without a sensor.</field>
      <field type="int16_t[3]" name="torque_dnmm">F/T sensor torque when PALP_STATUS_FT_PRESENT: Tx, Ty, Tz in 0.1 N*mm, sensor frame. All zero (and truncated away) without a sensor.</field>
    </message>
    <!-- ================================================================ real-time, classic CAN -->
    <message id="44002" name="SETPOINT_LINK">
      <description>Real-time, host to board, classic CAN: the set-point of one link (8 B). Six frames with the same seq make one set-point; the board applies it when all six have arrived.</description>
      <field type="uint16_t" name="ref">As SETPOINT6.ref.</field>
      <field type="int16_t" name="vel" units="mm/s" multiplier="1E-2">As SETPOINT6.vel.</field>
      <field type="int16_t" name="force_ff_mn">As SETPOINT6.force_ff_mn.</field>
      <field type="uint8_t" name="seq">Low 8 bits of the set-point sequence number.</field>
      <field type="uint8_t" name="link_mode">Bits 0..3: link index 0..5. Bits 4..7: PALP_MODE.</field>
    </message>
    <message id="44003" name="TELEMETRY_LINK">
      <description>Real-time, board to host, classic CAN: the state of one link (8 B). Sent for links 0..5, then PALP_BOARD_STATUS closes the sample.</description>
      <field type="uint16_t" name="link_um">As TELEMETRY6.link_um.</field>
      <field type="uint16_t" name="p1" units="kPa" multiplier="1E-2">As TELEMETRY6.p1.</field>
      <field type="uint16_t" name="p2" units="kPa" multiplier="1E-2">As TELEMETRY6.p2.</field>
      <field type="uint8_t" name="seq">Low 8 bits of the telemetry sequence number.</field>
      <field type="uint8_t" name="link_mode">Bits 0..3: link index 0..5. Bits 4..7: PALP_MODE.</field>
    </message>
    <message id="44004" name="BOARD_STATUS">
      <description>Real-time, board to host, classic CAN: closes one telemetry sample (8 B).</description>
      <field type="uint32_t" name="t_us" units="us">As TELEMETRY6.t_us.</field>
      <field type="uint16_t" name="status" enum="PALP_STATUS" display="bitmask">Board status bits.</field>
      <field type="uint8_t" name="seq">Low 8 bits of the telemetry sequence number.</field>
      <field type="uint8_t" name="setpoint_seq">Low 8 bits of the last applied set-point seq.</field>
    </message>
    <message id="44005" name="WRENCH_FORCE">
      <description>Real-time, board to host, classic CAN, only with an F/T sensor: the wrench's force (7 B), sent after the TELEMETRY_LINK frames, before WRENCH_TORQUE.</description>
      <field type="int16_t[3]" name="force_mn">As TELEMETRY6.force_mn.</field>
      <field type="uint8_t" name="seq">Low 8 bits of the telemetry sequence number.</field>
    </message>
    <message id="44006" name="WRENCH_TORQUE">
      <description>Real-time, board to host, classic CAN, only with an F/T sensor: the wrench's torque (7 B), sent after WRENCH_FORCE, before PALP_BOARD_STATUS.</description>
      <field type="int16_t[3]" name="torque_dnmm">As TELEMETRY6.torque_dnmm.</field>
      <field type="uint8_t" name="seq">Low 8 bits of the telemetry sequence number.</field>
    </message>
    <!-- ================================================================ control plane -->
    <message id="44100" name="PALP_HEARTBEAT">
      <description>Control plane, board to host, 1 Hz: liveness and state.</description>
      <field type="uint32_t" name="uptime_ms" units="ms">Time since boot.</field>
      <field type="uint16_t" name="status" enum="PALP_STATUS" display="bitmask">Board status bits.</field>
      <field type="uint16_t" name="setpoints_late">Ticks that ran without a new set-point since boot (wraps).</field>
      <field type="uint16_t" name="signing_rejects">State-changing messages refused as unsigned or badly signed since boot (wraps).</field>
      <field type="uint16_t" name="rx_errors">Real-time or control frames the board rejected since boot (wraps).</field>
      <field type="uint8_t" name="state" enum="PALP_STATE">Board state.</field>
      <field type="uint8_t" name="mode" enum="PALP_MODE">Mode the board is running.</field>
    </message>
    <message id="44101" name="PALP_VERSION">
      <description>Control plane, board to host, at boot and on PALP_CMD_REQUEST_VERSION: the version handshake. The host refuses to arm unless protocol_version and schema_hash equal its own.</description>
      <field type="uint32_t" name="schema_hash">32-bit hash of the canonical dialect (protocol/README.md, "Schema hash").</field>
      <field type="uint32_t" name="firmware_version">Firmware version, major &lt;&lt; 16 | minor &lt;&lt; 8 | patch.</field>
      <field type="uint16_t" name="protocol_version">The dialect's version element.</field>
      <field type="uint8_t" name="node">The board's CAN node id.</field>
      <field type="uint8_t" name="capabilities" display="bitmask">Bit 0: CAN FD frames. Bit 1: F/T sensor. Bit 2: signing key provisioned.</field>
      <field type="char[16]" name="board_name">Board name, NUL-padded ASCII.</field>
    </message>
    <message id="44102" name="PALP_PARAM_REQUEST">
      <description>Control plane, host to board: read one parameter (by name or index) or list them all. Answered by PALP_PARAM_VALUE (one per parameter for a list).</description>
      <field type="int16_t" name="param_index">Index to read, or -1: read by param_id, or -2: list all.</field>
      <field type="char[16]" name="param_id">Parameter name when param_index is -1, NUL-padded ASCII.</field>
    </message>
    <message id="44103" name="PALP_PARAM_VALUE">
      <description>Control plane, board to host: a parameter's value, in reply to a request or a set.</description>
      <field type="float" name="value">Current value (after a set: the value now in force).</field>
      <field type="uint16_t" name="param_count">Number of parameters on the board.</field>
      <field type="uint16_t" name="param_index">Index of this parameter (65535 when result is not ACCEPTED).</field>
      <field type="char[16]" name="param_id">Parameter name, NUL-padded ASCII.</field>
      <field type="uint8_t" name="param_type" enum="PALP_PARAM_TYPE">How to read value.</field>
      <field type="uint8_t" name="result" enum="PALP_RESULT">ACCEPTED, or why a request or set was refused.</field>
    </message>
    <message id="44104" name="PALP_PARAM_SET">
      <description>Control plane, host to board: set one parameter. State-changing: signed once a key is provisioned. Answered by PALP_PARAM_VALUE.</description>
      <field type="float" name="value">New value.</field>
      <field type="char[16]" name="param_id">Parameter name, NUL-padded ASCII.</field>
      <field type="uint8_t" name="param_type" enum="PALP_PARAM_TYPE">How to read value.</field>
    </message>
    <message id="44105" name="PALP_COMMAND">
      <description>Control plane, host to board: a command. Answered by PALP_COMMAND_ACK with the same command and request_id.</description>
      <field type="float" name="param1">First argument (see PALP_CMD).</field>
      <field type="float" name="param2">Second argument.</field>
      <field type="float" name="param3">Third argument.</field>
      <field type="float" name="param4">Fourth argument.</field>
      <field type="uint16_t" name="command" enum="PALP_CMD">The command.</field>
      <field type="uint8_t" name="request_id">Chosen by the host, echoed in the ack.</field>
      <extensions/>
      <field type="uint16_t" name="protocol_version">The sender's protocol version (the dialect's version element). The board refuses ARM with PALP_RESULT_VERSION_MISMATCH unless it and schema_hash are its own; 0 (an older host that leaves the field out) never matches.</field>
      <field type="uint32_t" name="schema_hash">The sender's schema hash (protocol/README.md, "Schema hash").</field>
    </message>
    <message id="44106" name="PALP_COMMAND_ACK">
      <description>Control plane, board to host: the result of a command.</description>
      <field type="int32_t" name="result_param">Detail: for FAULT_ACTIVE the PALP_FAULT_CODE, for REFUSED the PALP_STATUS bits that prevented it, else 0.</field>
      <field type="uint16_t" name="command" enum="PALP_CMD">The command acknowledged.</field>
      <field type="uint8_t" name="result" enum="PALP_RESULT">Outcome.</field>
      <field type="uint8_t" name="request_id">request_id of the command.</field>
    </message>
    <message id="44107" name="PALP_FAULT">
      <description>Control plane, board to host: a fault latched (sent once when it latches, again on request).</description>
      <field type="float" name="value">Value that tripped the fault, unit per PALP_FAULT_CODE.</field>
      <field type="uint16_t" name="code" enum="PALP_FAULT_CODE">What went wrong.</field>
      <field type="uint8_t" name="link">Link index 0..5, or 255 when not link-specific.</field>
      <field type="char[40]" name="text">Human-readable detail, NUL-padded ASCII.</field>
    </message>
    <message id="44108" name="PALP_SETUP_SIGNING">
      <description>Control plane, host to board: provision the per-device signing key. Accepted unsigned only while no key is provisioned; replacing a key must be signed with the old one. An all-zero key removes signing (signed only).</description>
      <field type="uint64_t" name="initial_timestamp">Signing timestamp to start from, 10 us units since 2015-01-01 00:00 UTC.</field>
      <field type="uint8_t[32]" name="secret_key">The 32-byte secret.</field>
    </message>
  </messages>
</mavlink>
