"""The agents shipped with the library, by the policy-kind name that selects them.

``"pretrained"`` is the library's default agent and ``"pretrained-prop"`` the agent of the paper's
``prop`` setting; today both are the same file, ``pretrained.pt`` in this folder (a policy file of
``whipple_rl.policy_file``). A later default agent can be another file: change its entry here.
This module imports nothing but ``pathlib``, so every layer may read it.
"""
from __future__ import annotations

from pathlib import Path

#: the folder of the shipped files
ASSETS_DIR = Path(__file__).resolve().parent

#: shipped agent files by policy-kind name
SHIPPED_AGENTS: dict[str, Path] = {
    "pretrained": ASSETS_DIR / "pretrained.pt",
    "pretrained-prop": ASSETS_DIR / "pretrained.pt",
}


def shipped_agent_path(name: str) -> Path:
    """The file of the shipped agent ``name`` (it may be absent); ``ValueError`` listing the names."""
    try:
        return SHIPPED_AGENTS[name]
    except KeyError:
        raise ValueError(f"unknown shipped agent {name!r}; valid names: "
                         f"{', '.join(sorted(SHIPPED_AGENTS))}") from None


__all__ = ["ASSETS_DIR", "SHIPPED_AGENTS", "shipped_agent_path"]
