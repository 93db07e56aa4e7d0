"""The preliminary global search (paper section 4.3) and its atlas.

- :mod:`pitchbot.search.grids`: the paper's grid, custom grids (SPEC strings),
  Sobol / random samplers and the 0.01 refinement.
- :mod:`pitchbot.search.run`: the chunked, resumable runner (:func:`run_search`).
- :mod:`pitchbot.search.atlas`: the Parquet atlas, its metadata, loading,
  summary (:func:`atlas_info`) and the nearest-target query under the paper's J.
- :mod:`pitchbot.search.plots`: Fig. 7 / Fig. 20 (matplotlib; imported on demand).
"""

from pitchbot.search.atlas import J_WEIGHTS, Atlas, atlas_info, criterion, load_atlas
from pitchbot.search.grids import (
    BASE_POINT,
    Axis,
    GridSpec,
    RefineSpec,
    SampleSpec,
    SearchSpec,
    make_search_spec,
    paper_grid,
    parse_spec,
)
from pitchbot.search.run import SearchInterrupted, parts_dir_for, run_search

__all__ = [
    "Atlas",
    "Axis",
    "BASE_POINT",
    "GridSpec",
    "J_WEIGHTS",
    "RefineSpec",
    "SampleSpec",
    "SearchInterrupted",
    "SearchSpec",
    "atlas_info",
    "criterion",
    "load_atlas",
    "make_search_spec",
    "paper_grid",
    "parse_spec",
    "parts_dir_for",
    "run_search",
]

from pitchbot.api import callable_package  # noqa: E402

callable_package(__name__)  # pitchbot.search(...) calls pitchbot.api.search(...)
