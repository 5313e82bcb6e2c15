"""``aecnav-link`` v1: the one codec of the robot link (docs/robot-link.md is its specification).

Both ends use this module: the workstation client (``client.py``) and the bridge (``bridge.py``,
real robot or emulator). Every message is one binary WebSocket message: a 24-byte little-endian
header followed by a typed body. :func:`decode` is strict: a wrong magic, major version, type,
length, enum value, non-finite number or an over-cap size raises :class:`LinkError` with the
reason; it never raises anything else, whatever the bytes.

Imports the standard library only (images are encoded by ``images.py``).
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import json
import math
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any

MAGIC = b"AECN"
VERSION = 1
MINOR = 1
SUBPROTOCOL = "aecnav.v1"
HEADER = struct.Struct("<4sBBHIQI")
"""magic, version, msg_type, flags, seq, stamp_ns, body_len: 24 bytes."""
MAX_MESSAGE_BYTES = 8 * 1024 * 1024
"""Cap of one whole message (header + body); raw 640x480 RGB + uint16 depth is 1.5 MiB."""
MAX_JSON_BYTES = 64 * 1024
"""Cap of a HELLO body."""
MAX_IMAGE_SIDE = 4096
NONCE_BYTES = 32
U32 = 0xFFFFFFFF


from aecnav_plugins.robots.go2.messages import *  # noqa: F401,F403  (the messages travel with their codec)
from aecnav_plugins.robots.go2.messages import (MAX_TTL_MS, BridgeState, Body, Challenge, CmdMode, CmdStop, CmdVel,
                                                CmdWaypoint, ColorEnc, DepthEnc, Frame, Hello, LinkError, Mode, MsgType,
                                                Ping, Pong, Pose, Reason, State, Status, StopLevel, Truth, WpRef)

_FRAME = struct.Struct("<IQQ3f4f3ffHH4fffBBHII")
_STATE = struct.Struct("<Q3f4f3ffIfBBH")
_TRUTH = struct.Struct("<IHHII")
_VEL = struct.Struct("<fffHHI")
_WP = struct.Struct("<BBHfffffffII")
_STOP = struct.Struct("<BBH")
_MODE = struct.Struct("<BBH")
_STATUS = struct.Struct("<IIBBHIHBBQfff")
_PING = struct.Struct("<Q")
_PONG = struct.Struct("<QQQ")
_TYPE_OF = {Hello: MsgType.HELLO, Challenge: MsgType.CHALLENGE, Frame: MsgType.FRAME, State: MsgType.STATE,
            Truth: MsgType.TRUTH, CmdVel: MsgType.CMD_VEL, CmdWaypoint: MsgType.CMD_WAYPOINT, CmdStop: MsgType.CMD_STOP,
            CmdMode: MsgType.CMD_MODE, Status: MsgType.STATUS, Ping: MsgType.PING, Pong: MsgType.PONG}


def _pose_fields(p: Pose) -> tuple:
    return (p.x, p.y, p.z, p.qw, p.qx, p.qy, p.qz, p.vx, p.vy, p.vz, p.yaw_rate)


def _json(data: dict[str, Any]) -> bytes:
    return json.dumps(data, separators=(",", ":"), allow_nan=False).encode("utf-8")


def encode_body(msg: Body) -> bytes:
    """The body bytes of ``msg`` (no header)."""
    if isinstance(msg, Hello):
        return _json(msg.data)
    if isinstance(msg, Challenge):
        return bytes(msg.nonce)
    if isinstance(msg, Frame):
        fixed = _FRAME.pack(msg.frame_no, msg.t_capture_ns, msg.t_pose_ns, *_pose_fields(msg.pose), msg.width, msg.height,
                            msg.fx, msg.fy, msg.cx, msg.cy, msg.depth_scale, msg.depth_max_m, int(msg.color_enc),
                            int(msg.depth_enc), msg.calib_id, len(msg.color), len(msg.depth))
        return fixed + bytes(msg.color) + bytes(msg.depth)
    if isinstance(msg, State):
        return _STATE.pack(msg.t_pose_ns, *_pose_fields(msg.pose), msg.fsm, msg.body_height, msg.battery,
                           int(msg.bridge_state), 0)
    if isinstance(msg, Truth):
        info = _json(msg.info)
        return _TRUTH.pack(msg.frame_no, msg.width, msg.height, len(msg.instance_ids), len(msg.room_ids)) + \
            msg.instance_ids + msg.room_ids + info
    if isinstance(msg, CmdVel):
        return _VEL.pack(msg.vx, msg.vy, msg.wz, msg.ttl_ms, msg.flags, msg.ref_frame_no)
    if isinstance(msg, CmdWaypoint):
        return _WP.pack(int(msg.ref), msg.wp_flags, 0, msg.x, msg.y, msg.yaw, msg.max_v, msg.max_w, msg.pos_tol,
                        msg.yaw_tol, msg.timeout_ms, msg.ref_frame_no)
    if isinstance(msg, CmdStop):
        return _STOP.pack(int(msg.level), msg.reason, 0)
    if isinstance(msg, CmdMode):
        return _MODE.pack(int(msg.mode), 0, 0)
    if isinstance(msg, Status):
        return _STATUS.pack(msg.acked_seq, msg.active_seq, int(msg.state), int(msg.reason), min(msg.last_cmd_age_ms, 0xFFFF),
                            msg.robot_fsm, msg.ttl_ms, msg.battery, msg.flags, msg.t_last_pose_ns,
                            msg.cmd_vx, msg.cmd_vy, msg.cmd_wz)
    if isinstance(msg, Ping):
        return _PING.pack(msg.t1_ns)
    if isinstance(msg, Pong):
        return _PONG.pack(msg.t1_ns, msg.t2_ns, msg.t3_ns)
    raise TypeError(f"not an aecnav-link message: {type(msg).__name__}")


def encode(msg: Body, seq: int, stamp_ns: int, flags: int = 0) -> bytes:
    """One whole message: header + body. ``seq`` must increase per sender and session."""
    body = encode_body(msg)
    if HEADER.size + len(body) > MAX_MESSAGE_BYTES:
        raise LinkError(f"{type(msg).__name__} of {len(body)} bytes is over the {MAX_MESSAGE_BYTES}-byte message cap")
    return HEADER.pack(MAGIC, VERSION, int(_TYPE_OF[type(msg)]), flags, seq & U32, stamp_ns, len(body)) + body


# ---------------------------------------------------------------------------------------------
# Decoding
# ---------------------------------------------------------------------------------------------


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise LinkError(f"{name}: non-finite number")


def _enum(cls: type[enum.IntEnum], value: int, what: str) -> Any:
    try:
        return cls(value)
    except ValueError:
        raise LinkError(f"{what}: unknown value {value}") from None


def _unpack(st: struct.Struct, body: bytes, what: str) -> tuple:
    if len(body) < st.size:
        raise LinkError(f"{what}: body of {len(body)} bytes, needs {st.size}")
    return st.unpack_from(body, 0)


def _pose(v: tuple) -> Pose:
    _finite("pose", *v)
    if abs(math.sqrt(v[3] ** 2 + v[4] ** 2 + v[5] ** 2 + v[6] ** 2) - 1.0) > 1e-3:
        raise LinkError("pose: quaternion is not unit length")
    return Pose(*v)


def decode_json(body: bytes, what: str = "HELLO") -> dict[str, Any]:
    if len(body) > MAX_JSON_BYTES:
        raise LinkError(f"{what}: {len(body)} bytes of JSON, cap {MAX_JSON_BYTES}")
    try:
        data = json.loads(body.decode("utf-8"), parse_constant=_reject_constant)
    except LinkError:
        raise
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise LinkError(f"{what}: not UTF-8 JSON ({type(exc).__name__})") from None
    if not isinstance(data, dict):
        raise LinkError(f"{what}: JSON must be an object")
    return data


def _reject_constant(name: str) -> Any:
    raise LinkError(f"JSON constant {name} is not allowed")


def _decode_frame(body: bytes) -> Frame:
    v = _unpack(_FRAME, body, "FRAME")
    frame_no, t_cap, t_pose = v[0:3]
    pose = _pose(v[3:14])
    width, height = v[14:16]
    fx, fy, cx, cy, scale, dmax = v[16:22]
    _finite("FRAME intrinsics", fx, fy, cx, cy, scale, dmax)
    if not (0 < width <= MAX_IMAGE_SIDE and 0 < height <= MAX_IMAGE_SIDE):
        raise LinkError(f"FRAME: image size {width}x{height} outside 1..{MAX_IMAGE_SIDE}")
    if fx <= 0 or fy <= 0 or scale <= 0 or dmax <= 0:
        raise LinkError("FRAME: fx, fy, depth_scale and depth_max must be positive")
    color_enc = _enum(ColorEnc, v[22], "FRAME color_enc")
    depth_enc = _enum(DepthEnc, v[23], "FRAME depth_enc")
    color_len, depth_len = v[25], v[26]
    end = _FRAME.size + color_len + depth_len
    if end > len(body):
        raise LinkError(f"FRAME: blobs of {color_len}+{depth_len} bytes overrun the {len(body)}-byte body")
    if color_enc == ColorEnc.RAW_RGB8 and color_len != width * height * 3:
        raise LinkError(f"FRAME: raw colour of {color_len} bytes for {width}x{height}")
    if depth_enc == DepthEnc.RAW_U16 and depth_len != width * height * 2:
        raise LinkError(f"FRAME: raw depth of {depth_len} bytes for {width}x{height}")
    color = bytes(body[_FRAME.size:_FRAME.size + color_len])
    depth = bytes(body[_FRAME.size + color_len:end])
    return Frame(frame_no, t_cap, t_pose, pose, width, height, fx, fy, cx, cy, scale, dmax, color_enc, depth_enc,
                 v[24], color, depth)


def _decode_truth(body: bytes) -> Truth:
    frame_no, w, h, n_inst, n_room = _unpack(_TRUTH, body, "TRUTH")
    if not (0 < w <= MAX_IMAGE_SIDE and 0 < h <= MAX_IMAGE_SIDE):
        raise LinkError(f"TRUTH: image size {w}x{h} outside 1..{MAX_IMAGE_SIDE}")
    start = _TRUTH.size
    if start + n_inst + n_room > len(body):
        raise LinkError("TRUTH: blobs overrun the body")
    inst = bytes(body[start:start + n_inst])
    rooms = bytes(body[start + n_inst:start + n_inst + n_room])
    info = decode_json(bytes(body[start + n_inst + n_room:]), "TRUTH info")
    return Truth(frame_no, w, h, inst, rooms, info)


def _decode_vel(body: bytes) -> CmdVel:
    vx, vy, wz, ttl, flags, ref = _unpack(_VEL, body, "CMD_VEL")
    _finite("CMD_VEL", vx, vy, wz)
    if not 0 < ttl <= MAX_TTL_MS:
        raise LinkError(f"CMD_VEL: ttl_ms {ttl} outside 1..{MAX_TTL_MS}")
    return CmdVel(vx, vy, wz, ttl, flags, ref)


def _decode_wp(body: bytes) -> CmdWaypoint:
    ref, wp_flags, _, x, y, yaw, max_v, max_w, pos_tol, yaw_tol, timeout, ref_frame = _unpack(_WP, body, "CMD_WAYPOINT")
    _finite("CMD_WAYPOINT", x, y, yaw, max_v, max_w, pos_tol, yaw_tol)
    if max_v < 0 or max_w < 0 or pos_tol <= 0 or yaw_tol <= 0:
        raise LinkError("CMD_WAYPOINT: limits must be >= 0 and tolerances > 0")
    if max(abs(x), abs(y)) > 1000.0:
        raise LinkError("CMD_WAYPOINT: a waypoint over 1 km away")
    if not 0 < timeout <= 600_000:
        raise LinkError(f"CMD_WAYPOINT: timeout_ms {timeout} outside 1..600000")
    return CmdWaypoint(x, y, yaw, _enum(WpRef, ref, "CMD_WAYPOINT ref"), wp_flags, max_v, max_w, pos_tol, yaw_tol,
                       timeout, ref_frame)


def _decode_status(body: bytes) -> Status:
    v = _unpack(_STATUS, body, "STATUS")
    _finite("STATUS", *v[10:13])
    return Status(v[0], v[1], _enum(BridgeState, v[2], "STATUS state"), _enum(Reason, v[3], "STATUS reason"), *v[4:10],
                  *v[10:13])


def _decode_state(body: bytes) -> State:
    v = _unpack(_STATE, body, "STATE")
    _finite("STATE", v[13])
    return State(v[0], _pose(v[1:12]), v[12], v[13], v[14], _enum(BridgeState, v[15], "STATE bridge_state"))


def decode_body(msg_type: MsgType, body: bytes) -> Body:
    """The typed body of a message whose header said ``msg_type``."""
    if msg_type == MsgType.HELLO:
        return Hello(decode_json(body))
    if msg_type == MsgType.CHALLENGE:
        if len(body) != NONCE_BYTES:
            raise LinkError(f"CHALLENGE: nonce of {len(body)} bytes, needs {NONCE_BYTES}")
        return Challenge(bytes(body))
    if msg_type == MsgType.FRAME:
        return _decode_frame(body)
    if msg_type == MsgType.STATE:
        return _decode_state(body)
    if msg_type == MsgType.TRUTH:
        return _decode_truth(body)
    if msg_type == MsgType.CMD_VEL:
        return _decode_vel(body)
    if msg_type == MsgType.CMD_WAYPOINT:
        return _decode_wp(body)
    if msg_type == MsgType.CMD_STOP:
        level, reason, _ = _unpack(_STOP, body, "CMD_STOP")
        return CmdStop(_enum(StopLevel, level, "CMD_STOP level"), reason)
    if msg_type == MsgType.CMD_MODE:
        return CmdMode(_enum(Mode, _unpack(_MODE, body, "CMD_MODE")[0], "CMD_MODE mode"))
    if msg_type == MsgType.STATUS:
        return _decode_status(body)
    if msg_type == MsgType.PING:
        return Ping(*_unpack(_PING, body, "PING"))
    if msg_type == MsgType.PONG:
        return Pong(*_unpack(_PONG, body, "PONG"))
    raise LinkError(f"unknown message type 0x{int(msg_type):02x}")


def decode(data: Any, max_bytes: int = MAX_MESSAGE_BYTES) -> tuple[Header, Body]:
    """(header, body) of one message; :class:`LinkError` with the reason for anything malformed.

    Bodies may grow at the end in later minor versions: bytes after the known content are ignored.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise LinkError("text message: aecnav-link messages are binary")
    data = bytes(data)
    if len(data) > max_bytes:
        raise LinkError(f"message of {len(data)} bytes is over the {max_bytes}-byte cap")
    if len(data) < HEADER.size:
        raise LinkError(f"truncated header ({len(data)} of {HEADER.size} bytes)")
    magic, version, msg_type, flags, seq, stamp_ns, body_len = HEADER.unpack_from(data, 0)
    if magic != MAGIC:
        raise LinkError("bad magic (not an aecnav-link message)")
    if version != VERSION:
        raise LinkError(f"protocol major version {version}; this end speaks {VERSION}")
    if HEADER.size + body_len != len(data):
        raise LinkError(f"header says {body_len} body bytes, message has {len(data) - HEADER.size}")
    mtype = _enum(MsgType, msg_type, "msg_type")
    try:
        body = decode_body(mtype, memoryview(data)[HEADER.size:].tobytes())
    except LinkError:
        raise
    except Exception as exc:  # belt and braces: decoding must never crash a server
        raise LinkError(f"{mtype.name}: undecodable ({type(exc).__name__})") from None
    return Header(mtype, seq, stamp_ns, flags), body


# ---------------------------------------------------------------------------------------------
# Authentication and the truth arrays
# ---------------------------------------------------------------------------------------------


def auth_digest(token: str, nonce: bytes) -> str:
    """hex HMAC-SHA256(token, nonce): what a client puts in its HELLO's ``auth``."""
    return hmac.new(token.encode("utf-8"), nonce, hashlib.sha256).hexdigest()


def check_auth(token: str, nonce: bytes, answer: Any) -> bool:
    """Constant-time comparison of a client's answer with the expected digest."""
    if not isinstance(answer, str) or len(answer) > 128:
        return False
    return hmac.compare_digest(auth_digest(token, nonce).encode("ascii"), answer.encode("utf-8", "replace"))


def pack_array(raw: bytes) -> bytes:
    return zlib.compress(raw, 1)


def unpack_array(blob: bytes, expected_bytes: int, what: str) -> bytes:
    """zlib-inflate at most ``expected_bytes`` (a zip bomb cannot grow past it)."""
    try:
        d = zlib.decompressobj()
        out = d.decompress(blob, expected_bytes)
    except zlib.error:
        raise LinkError(f"{what}: not zlib data") from None
    if len(out) != expected_bytes or d.unconsumed_tail:
        raise LinkError(f"{what}: inflates to the wrong size")
    return out


@dataclass
class SeqGuard:
    """Per-session replay and reorder guard: a message's seq must exceed the last accepted one."""

    last: int = field(default=-1)

    def accept(self, seq: int) -> bool:
        if seq <= self.last:
            return False
        self.last = seq
        return True
