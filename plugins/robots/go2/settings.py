"""Settings of the ``go2`` robot backend (imports pydantic only).

The token is not a setting: settings are saved with the results, a secret must not be. The backend
reads it from the environment variable ``token_env`` (``aecnav robot go2 --token`` sets it).
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field


class Go2Settings(BaseModel):
    """A Go2 behind ``aecnav robot bridge``, driven with waypoints from the agent's discrete actions."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    url: str = Field("ws://127.0.0.1:8765", description="the bridge's address: ws://HOST:PORT or wss://HOST:PORT")
    token_env: str = Field("AECNAV_ROBOT_TOKEN", description="environment variable holding the bridge's token")
    target: str = Field("coffee_machine", description="the goal category of the episode (aecnav robot go2 --target sets it)")
    connect_timeout_s: float = Field(15.0, gt=0, le=3600, description="give up when no session with the bridge comes up within this, seconds")
    max_frame_age_s: float = Field(0.5, gt=0, le=60, description="frames older than this on arrival are dropped, seconds")
    forward_m: float = Field(0.25, gt=0, le=5, description="MOVE_FORWARD as a body-relative waypoint of this length, metres (= nav.control.forward_m)")
    turn_deg: float = Field(30.0, gt=0, le=180, description="TURN_LEFT/RIGHT as a waypoint turning this far in place, degrees (= nav.control.turn_deg)")
    max_v: float = Field(0.5, gt=0, le=5, description="forward speed limit of the waypoints, m/s (the bridge clamps to its own limits too)")
    max_w: float = Field(1.0, gt=0, le=10, description="turn rate limit of the waypoints, rad/s")
    pos_tol: float = Field(0.04, gt=0, le=1, description="a waypoint is reached within this distance, metres")
    yaw_tol: float = Field(0.015, gt=0, le=1, description="and within this heading error, radians (turns end on the "
                           "start heading plus whole turns, as in a simulator)")
    step_timeout_s: float = Field(8.0, gt=0, le=600, description="an action neither reached nor failed within this is stopped, seconds")
    color: Literal["jpeg", "raw"] = Field("jpeg", description="colour encoding asked of the bridge (raw for loopback)")
    depth: Literal["png16", "raw"] = Field("png16", description="depth encoding asked of the bridge (16-bit PNG is lossless)")
    truth: bool = Field(False, description="EMULATOR ONLY: ask for ground truth with each frame (oracle perception); a real bridge has none")
    cafile: Optional[str] = Field(None, description="wss://: CA bundle (PEM) that signed the bridge's certificate")
    insecure_tls: bool = Field(False, description="wss://: skip certificate checks (self-signed test setups only)")
    step_log: Optional[str] = Field(None, description="diagnostics: append one JSON line per action to this file (the "
                                    "waypoint, the bridge's answer, the next frame's capture and pose times and pose)")
