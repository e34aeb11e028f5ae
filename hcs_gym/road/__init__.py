"""Road geometry: tangent-continuous chains of straight segments and circular arcs.

* :mod:`hcs_gym.road.geometry` - the immutable :class:`Road` (start pose, segments, width), its JSON
  spec and geometry queries (points, headings, projection, preview points);
* :mod:`hcs_gym.road.table` - the segment table the compiled kernels read a road from;
* :mod:`hcs_gym.road.projection` - projection onto the median (:func:`locate`, O(1) per step) and
  the preview points ahead (:func:`preview_into`), compiled;
* :mod:`hcs_gym.road.random_rows` and :mod:`hcs_gym.road.random_road` - seeded random roads
  (about 2 km by default), generated in compiled code from SplitMix64 draws (:mod:`hcs_gym.hashing`);
* :mod:`hcs_gym.road.shapes` - Fig. 9's s-curve (:func:`s_curve`);
* :mod:`hcs_gym.road.highway` - highway-env lanes or an env's road network, e.g. the track of
  ``racetrack-v1`` (:func:`from_highway_env`);
* :mod:`hcs_gym.road.resolve` - :func:`resolve_road` turns an env's ``road`` argument or reset option
  into a Road.
"""

from hcs_gym.hashing import episode_seed
from hcs_gym.layout import N_PREVIEW, PREVIEW_HORIZON_M, PREVIEW_SPACING_M
from hcs_gym.road.geometry import ROAD_SPEC_VERSION, Projection, Road
from hcs_gym.road.highway import from_highway_env
from hcs_gym.road.projection import locate, preview_into, wrap_angle
from hcs_gym.road.random_road import MIN_BEND_AND_STRAIGHT_M, RandomRoadConfig, random_road
from hcs_gym.road.random_rows import (
    G_A_MAX,
    G_A_MIN,
    G_L_MAX,
    G_L_MIN,
    G_LEAD_IN,
    G_LENGTH,
    G_R_MAX,
    G_R_MIN,
    G_WIDTH,
    generate_random_rows,
)
from hcs_gym.road.resolve import ROAD_GENERATORS, resolve_road
from hcs_gym.road.shapes import s_curve
from hcs_gym.road.table import (
    LEAD_LENGTH_M,
    MAX_PIECE_SWEEP_RAD,
    N_TABLE_COLUMNS,
    T_COS0,
    T_COS_STEP,
    T_CX,
    T_CY,
    T_KAPPA,
    T_LENGTH,
    T_PSI0,
    T_S0,
    T_SIN0,
    T_SIN_STEP,
    T_X0,
    T_Y0,
    TAIL_LENGTH_M,
    build_table,
    table_rows,
)

__all__ = [
    "G_A_MAX",
    "G_A_MIN",
    "G_LEAD_IN",
    "G_LENGTH",
    "G_L_MAX",
    "G_L_MIN",
    "G_R_MAX",
    "G_R_MIN",
    "G_WIDTH",
    "LEAD_LENGTH_M",
    "MAX_PIECE_SWEEP_RAD",
    "MIN_BEND_AND_STRAIGHT_M",
    "N_PREVIEW",
    "N_TABLE_COLUMNS",
    "PREVIEW_HORIZON_M",
    "PREVIEW_SPACING_M",
    "ROAD_GENERATORS",
    "ROAD_SPEC_VERSION",
    "TAIL_LENGTH_M",
    "T_COS0",
    "T_COS_STEP",
    "T_CX",
    "T_CY",
    "T_KAPPA",
    "T_LENGTH",
    "T_PSI0",
    "T_S0",
    "T_SIN0",
    "T_SIN_STEP",
    "T_X0",
    "T_Y0",
    "Projection",
    "RandomRoadConfig",
    "Road",
    "build_table",
    "episode_seed",
    "from_highway_env",
    "generate_random_rows",
    "locate",
    "preview_into",
    "random_road",
    "resolve_road",
    "s_curve",
    "table_rows",
    "wrap_angle",
]
