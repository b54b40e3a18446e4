"""The two LBSCNet configurations (docs/lbscnet-reference.md, "Configurations").

Every width of the graph follows from a handful of numbers; the ties come from the spec's graph:
  sem_c = (S, 2S, 4S)               SFE widths at scales 1, 2, 4; SGFE outputs 2S, 4S, 8S
  unet  = (2S, 4S, 8S, 16S, 16S)    inc, down1..down4; fusion k has C = unet[k+1] and its
                                    sem / com inputs must have C/2 channels
  com_c = (c1, c2, c3)              completion block widths; CCA_k works on c_k * Z / 2^k channels;
                                    bev_3 = res3 folded must have unet[3] / 2 = c3 * Z / 8 channels
SemanticKITTI: S = 32, com_c = (16, 32, 64), Z = 32 -> the published 24.7 M-parameter network.
"""

from dataclasses import dataclass, field, replace
from typing import Tuple


@dataclass(frozen=True)
class LBSCNetConfig:
    name: str
    grid: Tuple[int, int, int]              # voxels (x, y, z) at scale 1
    voxel_size: float                       # metres at scale 1
    lim_min: Tuple[float, float, float]     # metres, outer corner of voxel (0, 0, 0)
    num_classes: int                        # incl. 0 = empty
    class_names: Tuple[str, ...]
    sem_base: int = 32                      # S
    com_channels: Tuple[int, int, int] = (16, 32, 64)
    vfe_hidden: int = 16                    # VFELayerMinus width (output 2x)
    centre_voxel_size: float = 0.2          # the grid-centre quirk: this size at every scale
    crop_margin: float = 1e-4
    point_scales: Tuple[float, ...] = (0.5, 1.0)   # scales whose point features feed the VFE
    pool_scales: Tuple[int, ...] = (2, 4, 6, 8)    # SGFE context pooling sizes
    input_layout: str = "xyzr"
    frame: str = ""

    @property
    def lim_max(self):
        return tuple(float(m + n * self.voxel_size) for m, n in zip(self.lim_min, self.grid))

    @property
    def sem_channels(self):
        s = self.sem_base
        return (s, 2 * s, 4 * s)

    @property
    def unet_channels(self):
        s = self.sem_base
        return (2 * s, 4 * s, 8 * s, 16 * s, 16 * s)

    @property
    def num_sem_classes(self):
        return self.num_classes - 1

    def cca_channels(self):
        z = self.grid[2]
        return tuple(c * z // (2 ** (k + 1)) for k, c in enumerate(self.com_channels))

    def validate(self):
        x, y, z = self.grid
        if x % 16 or y % 16:
            raise ValueError(f"{self.name}: grid x, y must be multiples of 16 (4 U-Net poolings), got {self.grid}")
        if z % 8:
            raise ValueError(f"{self.name}: grid z must be a multiple of 8 (stride-2 in_layer + 2 poolings, scale 8)")
        u = self.unet_channels
        c1, c2, c3 = self.cca_channels()
        if c3 != u[3] // 2:
            raise ValueError(f"{self.name}: bev_3 = res3 folded has {c3} channels, fusion2 needs {u[3] // 2}")
        if self.vfe_hidden * 4 < 1 or len(self.class_names) != self.num_classes:
            raise ValueError(f"{self.name}: {len(self.class_names)} class names for {self.num_classes} classes")
        return self

    def cropped(self, grid):
        """Same widths on a smaller grid (used by the tests; z must stay, the CCA widths depend on it)."""
        if grid[2] != self.grid[2]:
            raise ValueError("the completion CCA widths depend on z; keep grid z")
        return replace(self, name=self.name + "_cropped", grid=tuple(grid)).validate()


KITTI_CLASSES = ("empty", "car", "bicycle", "motorcycle", "truck", "other-vehicle", "person", "bicyclist",
                 "motorcyclist", "road", "parking", "sidewalk", "other-ground", "building", "fence",
                 "vegetation", "trunk", "terrain", "pole", "traffic-sign")

# henav::sim::SemanticClass values 0..7 (docs/sim.md): the class id IS the sim value.
HENAV_SIM_CLASSES = ("empty", "floor", "wall", "pillar", "ring", "barrier", "trunk", "canopy")

SEMANTICKITTI = LBSCNetConfig(
    name="semantickitti",
    grid=(256, 256, 32), voxel_size=0.2, lim_min=(0.0, -25.6, -2.0),
    num_classes=20, class_names=KITTI_CLASSES,
    sem_base=32, com_channels=(16, 32, 64), vfe_hidden=16, centre_voxel_size=0.2,
    frame="LiDAR (velodyne) frame of the scan: x forward, y left, z up",
).validate()

# Robot-local: 6.4 m ahead x 9.6 m wide x 3.2 m high at 0.1 m. The 640x480 camera (fx = 387.2)
# has a 79.2 deg horizontal FOV: at 5 m depth it spans +-4.13 m, inside +-4.8 m. z from -0.2 m
# (floor at z = 0 lies in voxel 2) to 3.0 m covers the flyable 0..2.5 m plus margin.
ROBOT_LOCAL = LBSCNetConfig(
    name="robot_local",
    grid=(64, 96, 32), voxel_size=0.1, lim_min=(0.0, -4.8, -0.2),
    num_classes=8, class_names=HENAV_SIM_CLASSES,
    sem_base=16, com_channels=(8, 16, 32), vfe_hidden=16, centre_voxel_size=0.1,
    frame="robot-local, yaw-aligned with the body, gravity-aligned: x forward from the robot's "
          "position, y left, z = height above the world floor",
).validate()

CONFIGS = {c.name: c for c in (SEMANTICKITTI, ROBOT_LOCAL)}

# Test configurations for the committed C++ parity fixtures (tests/data/lbscnet/): the same graph
# with the narrowest widths the graph's ties allow (S = 4, z = 16: c3 * z / 8 = 8 S gives
# com = (4, 8, 16)) so the files stay far below 2 MB. They keep their parent's conventions
# (voxel size, class list, grid-centre quirk, frame). S = 4 also makes the U-Net concat slices
# unaligned to the C++ engine's 16-channel blocks, which exercises its copy path; the full-width
# configurations (live test) exercise the zero-copy path.
SEMANTICKITTI_TINY = replace(
    SEMANTICKITTI, name="semantickitti_tiny", grid=(16, 16, 16), lim_min=(0.0, -1.6, -2.0),
    sem_base=4, com_channels=(4, 8, 16), vfe_hidden=8).validate()
ROBOT_LOCAL_TINY = replace(
    ROBOT_LOCAL, name="robot_local_tiny", grid=(32, 16, 16), lim_min=(0.0, -0.8, -0.2),
    sem_base=4, com_channels=(4, 8, 16), vfe_hidden=16).validate()
TEST_CONFIGS = {c.name: c for c in (SEMANTICKITTI_TINY, ROBOT_LOCAL_TINY)}


def get_config(name):
    """A named configuration; "<name>@XxYxZ" is <name> cropped to that grid (same widths)."""
    base, _, grid = name.partition("@")
    try:
        cfg = {**CONFIGS, **TEST_CONFIGS}[base]
    except KeyError:
        raise ValueError(f"unknown config {base!r}; choose one of {sorted(CONFIGS) + sorted(TEST_CONFIGS)}") from None
    if grid:
        cfg = cfg.cropped(tuple(int(v) for v in grid.split("x")))
    return cfg
