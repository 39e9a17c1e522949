"""Exported policies (self-contained files) and SHAP explanations of a policy.

``load_policy`` and ``export_policy`` import torch only when called; SHAP is imported only by
:func:`explain_policy`.
"""
from whipple_rl.explain.export import (PolicyFormatError, TorchPolicy, export_policy, load_policy_file,
                                       read_policy_metadata)
from whipple_rl.explain.policies import (PRETRAINED_PATH, PretrainedNotAvailableError, check_layout, live_policy,
                                         load_policy, split_policy_list)


def explain_policy(*args, **kwargs):
    """SHAP explanation of a policy on the benchmark slalom: see :func:`whipple_rl.explain.shap_explain.explain_policy`."""
    from whipple_rl.explain.shap_explain import explain_policy as _explain

    return _explain(*args, **kwargs)


__all__ = [
    "PRETRAINED_PATH", "PolicyFormatError", "PretrainedNotAvailableError", "TorchPolicy", "check_layout",
    "explain_policy", "export_policy", "live_policy", "load_policy", "load_policy_file", "read_policy_metadata",
    "split_policy_list",
]
