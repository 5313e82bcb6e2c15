"""The messages of ``aecnav-link`` v1 as typed values: enums and bodies (docs/robot-link.md).

Plain data only; ``protocol.py`` encodes and decodes them (and re-exports every name here).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, Union

MAX_TTL_MS = 1000
"""No motion command may live longer than this after the bridge received it."""


class LinkError(ValueError):
    """A message that does not decode; ``str(exc)`` is the reason (sent back in logs, never a crash)."""


class MsgType(enum.IntEnum):
    HELLO = 0x01
    FRAME = 0x02
    STATE = 0x03
    CHALLENGE = 0x04
    TRUTH = 0x05
    CMD_VEL = 0x10
    CMD_WAYPOINT = 0x11
    CMD_STOP = 0x12
    CMD_MODE = 0x13
    STATUS = 0x20
    PING = 0x30
    PONG = 0x31


CLIENT_TYPES = frozenset({MsgType.HELLO, MsgType.CMD_VEL, MsgType.CMD_WAYPOINT, MsgType.CMD_STOP, MsgType.CMD_MODE,
                          MsgType.PING, MsgType.PONG})
"""Types a bridge accepts from a workstation."""


class ColorEnc(enum.IntEnum):
    NONE = 0
    JPEG = 1
    PNG = 2
    RAW_RGB8 = 3


class DepthEnc(enum.IntEnum):
    NONE = 0
    PNG16 = 1
    RAW_U16 = 2


class StopLevel(enum.IntEnum):
    SOFT = 0
    """Move(0,0,0) + StopMove; motion may resume with the next command."""
    ESTOP = 1
    """Soft stop, then latched: no motion until CMD_MODE CLEAR_ESTOP."""
    ESTOP_DAMP = 2
    """E-stop and damp every joint (the robot sinks); latched like ESTOP."""


class Mode(enum.IntEnum):
    ARM = 1
    DISARM = 2
    CLEAR_ESTOP = 3


class WpRef(enum.IntEnum):
    BODY = 0
    """x, y, yaw relative to the body pose when the bridge received the waypoint."""
    ODOM = 1
    """x, y, yaw in the odometry frame."""


class BridgeState(enum.IntEnum):
    DISARMED = 0
    IDLE = 1
    VEL = 2
    WAYPOINT = 3
    ESTOP = 4
    FAULT = 5


class Reason(enum.IntEnum):
    OK = 0
    TTL_EXPIRED = 1
    LINK_LOST = 2
    STALE_POSE = 3
    STALE_FRAME = 4
    CLAMPED = 5
    REJECTED = 6
    WP_REACHED = 7
    WP_TIMEOUT = 8
    SDK_ERROR = 9
    ESTOP_LATCHED = 10
    NOT_ARMED = 11
    STOP_COMMANDED = 12
    BLOCKED = 13
    STOP_REFUSED = 14
    """The robot refused StopMove (after a retry): the bridge damped it; e-stop latched (v1.1)."""
    ROBOT_ERROR = 15
    """A motion call returned an error code (logged with it by the bridge) (v1.1)."""
    ROBOT_NOT_READY = 16
    """ARM refused: the robot is damped, joint-locked or still standing up (v1.1)."""


# ---------------------------------------------------------------------------------------------
# Messages
# ---------------------------------------------------------------------------------------------


@dataclass
class Header:
    msg_type: MsgType
    seq: int
    stamp_ns: int
    flags: int = 0


@dataclass
class Hello:
    """JSON body; keys documented in docs/robot-link.md (client and bridge send different keys)."""

    data: dict[str, Any]


@dataclass
class Challenge:
    nonce: bytes
    """32 random bytes; the client answers with HMAC-SHA256(token, nonce) in its HELLO."""


@dataclass
class Pose:
    """Body pose in the odometry frame (metres, quaternion w, x, y, z) and its velocity."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    qw: float = 1.0
    qx: float = 0.0
    qy: float = 0.0
    qz: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    yaw_rate: float = 0.0

    @property
    def yaw(self) -> float:
        """Heading about z, radians, from the quaternion."""
        return math.atan2(2.0 * (self.qw * self.qz + self.qx * self.qy), 1.0 - 2.0 * (self.qy ** 2 + self.qz ** 2))

    @classmethod
    def planar(cls, x: float, y: float, yaw: float, **kw: float) -> "Pose":
        return cls(x=x, y=y, qw=math.cos(yaw / 2.0), qz=math.sin(yaw / 2.0), **kw)


@dataclass
class Frame:
    frame_no: int
    t_capture_ns: int
    t_pose_ns: int
    pose: Pose
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_scale: float
    """Metres per depth unit (0.001 on a D455)."""
    depth_max_m: float
    color_enc: ColorEnc
    depth_enc: DepthEnc
    calib_id: int
    color: bytes
    depth: bytes


@dataclass
class State:
    t_pose_ns: int
    pose: Pose
    fsm: int = 0
    body_height: float = 0.0
    battery: int = 255
    bridge_state: BridgeState = BridgeState.DISARMED


@dataclass
class Truth:
    """EMULATOR ONLY: ground truth for the frame ``frame_no``; a real bridge never sends it."""

    frame_no: int
    width: int
    height: int
    instance_ids: bytes
    """zlib of (H, W) int32 little-endian."""
    room_ids: bytes
    """zlib of (H, W) int16 little-endian."""
    info: dict[str, Any]
    """JSON: categories {id: name}, room_types {id: type}, room_id, goal_instance_ids, distance_to_goal_m, ..."""


@dataclass
class CmdVel:
    vx: float
    vy: float
    wz: float
    ttl_ms: int = 300
    flags: int = 0
    ref_frame_no: int = 0


@dataclass
class CmdWaypoint:
    x: float
    y: float
    yaw: float
    ref: WpRef = WpRef.BODY
    wp_flags: int = 1
    """bit0 honour yaw, bit1 allow lateral motion."""
    max_v: float = 0.5
    max_w: float = 1.0
    pos_tol: float = 0.05
    yaw_tol: float = 0.05
    timeout_ms: int = 5000
    ref_frame_no: int = 0


@dataclass
class CmdStop:
    level: StopLevel = StopLevel.SOFT
    reason: int = 0


@dataclass
class CmdMode:
    mode: Mode


@dataclass
class Status:
    acked_seq: int
    active_seq: int
    """seq of the motion command in effect (or last finished); 0 = none."""
    state: BridgeState
    reason: Reason
    last_cmd_age_ms: int
    robot_fsm: int
    ttl_ms: int
    battery: int
    flags: int
    t_last_pose_ns: int
    cmd_vx: float
    cmd_vy: float
    cmd_wz: float
    """The velocity the bridge is commanding now (body frame)."""


@dataclass
class Ping:
    t1_ns: int


@dataclass
class Pong:
    t1_ns: int
    t2_ns: int
    t3_ns: int


Body = Union[Hello, Challenge, Frame, State, Truth, CmdVel, CmdWaypoint, CmdStop, CmdMode, Status, Ping, Pong]
