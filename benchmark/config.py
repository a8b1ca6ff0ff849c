"""The scenario: every quantity of the model, validated once at construction.

Defaults are the paper's values (the paper's §3.1 and §5.1, Table 2); fields marked ``source="ours"``
are choices the paper leaves open (documented in ``docs/model.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fieldspec
from fieldspec import spec

SENSOR_MODELS = ("exponential", "constant")
FLEET_MAPS = ("mean", "most_informed")
TARGET_POLICIES = ("evasive", "random")
START_LAYOUTS = ("bottom_edge", "random")
TARGET_REFLECTIONS = ("edges", "rounding")


@dataclass(frozen=True)
class EnvConfig(fieldspec.Config):
    """One scenario of the multi-AUV search task. Lengths in metres, speeds in m/s."""

    n_agents: int = spec(6, "fleet size N_A", minimum=1)
    n_targets: int = spec(6, "number of moving targets N_T", minimum=1)
    area_width: float = spec(1000.0, "mission area extent along x (m)", exclusive_minimum=0)
    area_height: float = spec(1000.0, "mission area extent along y (m)", exclusive_minimum=0)
    grid_x: int = spec(10, "grid cells along x", minimum=1)
    grid_y: int = spec(10, "grid cells along y", minimum=1)
    auv_speed: float = spec(2.0, "constant AUV speed v (m/s)", exclusive_minimum=0)
    target_speed: float = spec(2.0, "constant target speed (m/s)", minimum=0)
    sonar_radius: float = spec(200.0, "sonar detection radius R_s (m)", exclusive_minimum=0)
    comm_radius: float = spec(500.0, "communication radius R_c (m)", exclusive_minimum=0)
    safe_distance: float = spec(100.0, "safety distance d_safe (m)", exclusive_minimum=0)
    p_detect: float = spec(0.7, "filter detection probability P_D", exclusive_minimum=0, exclusive_maximum=1)
    p_false: float = spec(0.3, "filter false-alarm probability P_F", exclusive_minimum=0, exclusive_maximum=1)
    sensor_model: str = spec(
        "constant", "true sonar model: the filter's constant P_D, or Eq. 6's P_D(d)=exp(-d/R_s) (exponential)",
        source="ours", enum=SENSOR_MODELS
    )
    max_turn: float = spec(math.pi / 6, "largest heading change per step (rad)", exclusive_minimum=0, maximum=math.pi)
    dt: float = spec(1.0, "time step (s)", source="ours", exclusive_minimum=0)
    max_cycles: int = spec(500, "episode length in steps (N2)", minimum=1)
    start_layout: str = spec(
        "bottom_edge", "AUV start: evenly spaced on the bottom edge heading north, or random", source="ours",
        enum=START_LAYOUTS,
    )
    target_policy: str = spec("evasive", "target motion policy", source="ours", enum=TARGET_POLICIES)
    target_wander: float = spec(0.2, "std of a target's random heading change per step (rad)", source="ours", minimum=0)
    target_turn_rate: float = spec(
        math.pi / 12, "largest heading change of an evading target per step (rad)", source="ours", minimum=0
    )
    target_separation: float = spec(100.0, "distance targets keep from each other (m)", source="ours", minimum=0)
    target_reflection: str = spec(
        "edges", "where a target's velocity reflects: only off an edge it crossed (edges), or also wherever the "
                 "reflection formula's rounding moved it, as auv_search_v1 did (rounding: about a third of the "
                 "components each step, a fault kept to reproduce v1's numbers)",
        source="ours", enum=TARGET_REFLECTIONS,
    )
    eta: float = spec(0.98, "log-odds decay for cells not sensed on consecutive steps", source="ours",
                      exclusive_minimum=0, maximum=1)
    xi: float = spec(0.9, "TPM threshold for a detection", source="ours", exclusive_minimum=0.5, exclusive_maximum=1)
    fusion_weight: float = spec(
        0.0, "weight w of each neighbour's log-odds in the fusion (Eq. 13); 0 means the paper's 1 / N_A",
        source="ours", minimum=0, maximum=1,
    )
    fleet_map: str = spec(
        "mean", "the fleet's log-odds map for f2, f3: the mean of the AUVs' maps, or per cell the map of the "
                "AUV most certain about it (largest |Q|)", source="ours", enum=FLEET_MAPS,
    )
    q_clip: float = spec(20.0, "bound on |log-odds| so nothing overflows", source="ours", exclusive_minimum=0)
    obs_pose: bool = spec(
        True, "append the AUV's own pose to its observation: four planes, constant over the crop, holding "
              "cos(heading), sin(heading), x / area_width and y / area_height (false: the paper's four maps only)",
        source="ours",
    )
    start_margin: float = spec(
        50.0, "distance of the bottom-edge start line from the boundary (m); 0 starts on the boundary",
        source="ours", minimum=0,
    )
    obs_size: int = spec(7, "side L_o of the local observation crop (cells, odd)", source="ours", minimum=1)
    w_uncertainty: float = spec(1.0, "reward weight w1 (uncertainty reduction)", source="ours")
    w_exploration: float = spec(10.0, "reward weight w2 (exploration-rate gain)", source="ours")
    w_detection: float = spec(10.0, "reward weight w3 (first detections)", source="ours")
    w_collision: float = spec(1.0, "reward weight w4 (safety-distance violation)", source="ours")
    w_boundary: float = spec(1.0, "reward weight w5 (boundary hit)", source="ours")

    def check(self) -> None:
        if self.p_detect <= self.p_false:
            raise ValueError(
                f"EnvConfig.p_detect: must exceed p_false ({self.p_false}) or a detection carries no "
                f"information, got {self.p_detect}"
            )
        if self.start_margin > self.area_height:
            raise ValueError(
                f"EnvConfig.start_margin: must lie inside the area (area_height {self.area_height}), "
                f"got {self.start_margin}"
            )
        if self.fusion_weight * max(self.n_agents - 1, 0) > 1.0:
            raise ValueError(
                f"EnvConfig.fusion_weight: (n_agents - 1) * w must not exceed 1, or an AUV's own evidence would "
                f"count negatively; got w = {self.fusion_weight} with {self.n_agents} AUVs"
            )
        if self.obs_size % 2 == 0:
            raise ValueError(f"EnvConfig.obs_size: must be odd so the crop centres on the AUV, got {self.obs_size}")


    def memory_estimate(self) -> int:
        """Bytes one env holds at its peak step: the pairwise AUV arrays (distances, the
        communication and safety graphs, the fusion's weights: about four ``A x A`` float64s)
        and the per-AUV maps (beliefs, uncertainty, exploration, footprints, observation crops)."""
        a, c = self.n_agents, self.n_cells
        return 4 * 8 * a * a + 10 * 8 * a * c + 8 * 4 * a * self.obs_size**2

    @property
    def cell_width(self) -> float:
        return self.area_width / self.grid_x

    @property
    def cell_height(self) -> float:
        return self.area_height / self.grid_y

    @property
    def n_cells(self) -> int:
        return self.grid_x * self.grid_y

    @property
    def neighbour_weight(self) -> float:
        """The fusion weight in force: ``fusion_weight``, or the paper's ``1 / N_A`` when 0."""
        return self.fusion_weight if self.fusion_weight > 0 else 1.0 / self.n_agents

    @property
    def q_threshold(self) -> float:
        """Log-odds at which TPM equals ``xi`` (TPM >= xi  <=>  Q <= this)."""
        return math.log(1.0 / self.xi - 1.0)
