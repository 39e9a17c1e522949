"""The agents shipped with the library, by the policy-kind name that selects them.

``"pretrained"`` is the library's default agent (``pretrained.pt``: a residual agent of the
path-relative ``relcurv`` setting, the LQR baseline plus a learned correction) and
``"pretrained-prop"`` the agent of the paper's ``prop`` setting (``pretrained-prop.pt``, for
reproduction); both are policy files of ``whipple_rl.policy_file`` in this folder.
This module imports nothing but ``pathlib``, so every layer may read it.
"""
from __future__ import annotations

from pathlib import Path

#: the folder of the shipped files
ASSETS_DIR = Path(__file__).resolve().parent

#: shipped agent files by policy-kind name
SHIPPED_AGENTS: dict[str, Path] = {
    "pretrained": ASSETS_DIR / "pretrained.pt",
    "pretrained-prop": ASSETS_DIR / "pretrained-prop.pt",
}


def shipped_agent_path(name: str) -> Path:
    """The file of the shipped agent ``name`` (it may be absent); ``ValueError`` listing the names."""
    try:
        return SHIPPED_AGENTS[name]
    except KeyError:
        raise ValueError(f"unknown shipped agent {name!r}; valid names: "
                         f"{', '.join(sorted(SHIPPED_AGENTS))}") from None


__all__ = ["ASSETS_DIR", "SHIPPED_AGENTS", "shipped_agent_path"]
