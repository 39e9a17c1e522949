"""Path geometry (numpy only): elements, paths, nearest point, preview, random and benchmark paths.

See docs/paths.md. Units SI (m, rad); positions in the global frame G (x, y), headings about z.
"""
from .benchmark import BENCHMARK_A, BENCHMARK_ELEMENTS, BENCHMARK_SEGMENTS, benchmark_path
from .elements import Arc, CubicSegment, Element, LaneChange, Line
from .path import DEFAULT_WINDOW, Path
from .plotting import plot_path
from .preview import preview, preview_points
from .random_paths import HEADING_TOLERANCE, MIN_RANDOM_PATH_LENGTH, PathRanges, random_path

__all__ = ["Element", "Line", "Arc", "LaneChange", "CubicSegment", "Path", "DEFAULT_WINDOW",
           "preview", "preview_points", "PathRanges", "random_path", "MIN_RANDOM_PATH_LENGTH",
           "HEADING_TOLERANCE", "benchmark_path", "BENCHMARK_ELEMENTS", "BENCHMARK_SEGMENTS",
           "BENCHMARK_A", "plot_path"]
