"""Shared test configuration: headless plotting, one thread per process (2-core CI)."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:  # keep torch from oversubscribing the two cores
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass
