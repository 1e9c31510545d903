"""Camera extrinsics (T_table_camera) from a ChArUco board lying at a known pose on the table.

Print the board (:func:`board_image`), lay it on the table at a measured pose T_table_board, capture a
few colour images with the camera, then::

    T_table_camera = T_table_board  (T_camera_board)^-1

with T_camera_board from ``cv2.aruco.CharucoDetector.detectBoard`` (interpolated chessboard corners) and
``cv2.solvePnP`` on the board's corner coordinates. The board frame is OpenCV's: origin at the board's
top-left outer corner as printed, x along the rows (to the right on the print), y down the print, z into
the board. Several images are averaged (positions, sign-aligned quaternions).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..drivers.aruco import get_dictionary
from ..drivers.config import write_pose_file
from ..errors import ConfigError, DeviceError
from ..geometry import Pose3D, mat_to_quat
from ..types import CameraIntrinsics


@dataclass(frozen=True)
class CharucoBoardSpec:
    """Board layout: squares per row and column, square and marker sides (m), ArUco dictionary."""

    squares_x: int = 7
    squares_y: int = 5
    square_m: float = 0.04
    marker_m: float = 0.03
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if not 0 < self.marker_m < self.square_m:
            raise ConfigError(f"ChArUco board: marker_m ({self.marker_m}) must be in (0, square_m = {self.square_m})")
        if self.squares_x < 3 or self.squares_y < 3:
            raise ConfigError(f"ChArUco board needs at least 3 x 3 squares, got {self.squares_x} x {self.squares_y}")

    @property
    def size_m(self) -> tuple[float, float]:
        return self.squares_x * self.square_m, self.squares_y * self.square_m

    def board(self):
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_m, self.marker_m,
                                      get_dictionary(self.dictionary))


def board_image(spec: CharucoBoardSpec, px_per_m: float = 4000.0) -> np.ndarray:
    """The printable board, (H, W) uint8, no margin: pixel (u, v) is board point (u, v) / px_per_m."""
    w, h = (int(round(s * px_per_m)) for s in spec.size_m)
    return spec.board().generateImage((w, h), marginSize=0, borderBits=1)


@dataclass(frozen=True)
class BoardPose:
    camera_from_board: Pose3D  # T_camera_board
    corners: int
    reprojection_px: float


def estimate_board_pose(image: np.ndarray, intrinsics: CameraIntrinsics, spec: CharucoBoardSpec,
                        min_corners: int = 10) -> BoardPose:
    """T_camera_board from one image (RGB or grey); DeviceError when too few corners are found."""
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    board = spec.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(gray)
    n = 0 if ids is None else len(ids)
    if n < min_corners:
        raise DeviceError(f"ChArUco board not found: {n} corners detected, need {min_corners} (is the whole board "
                          f"in view, lit evenly, and {spec.squares_x}x{spec.squares_y} {spec.dictionary}?)")
    obj, img = board.matchImagePoints(corners, ids)
    K, dist = intrinsics.K, np.asarray(intrinsics.distortion, float)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise DeviceError("ChArUco board pose: solvePnP failed")
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img.reshape(-1, 2)) ** 2, axis=1))))
    R, _ = cv2.Rodrigues(rvec)
    return BoardPose(Pose3D(tvec.reshape(3), mat_to_quat(R)), n, err)


def camera_extrinsics(images: list[np.ndarray], intrinsics: CameraIntrinsics, spec: CharucoBoardSpec,
                      board_in_table: Pose3D) -> tuple[Pose3D, list[BoardPose]]:
    """T_table_camera averaged over ``images`` of the board lying at ``board_in_table`` (T_table_board)."""
    if not images:
        raise ConfigError("camera_extrinsics needs at least one image of the board")
    poses = [estimate_board_pose(im, intrinsics, spec) for im in images]
    cams = [board_in_table.compose(p.camera_from_board.inverse()) for p in poses]
    q0 = cams[0].quat
    q = np.mean([c.quat * (1.0 if np.dot(c.quat, q0) >= 0 else -1.0) for c in cams], axis=0)
    return Pose3D(np.mean([c.position for c in cams], axis=0), q), poses


def write_extrinsics(path: str | Path, camera: str, serial: str, pose: Pose3D, poses: list[BoardPose]) -> Path:
    """Write the ``extrinsics_file`` a camera section of the hardware configuration reads."""
    return write_pose_file(path, "T_table_camera", pose, camera=camera, serial=serial, images=len(poses),
                           reprojection_px=float(max(p.reprojection_px for p in poses)))
