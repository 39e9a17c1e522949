"""Loading policies of every kind, and SHAP explanations of a policy.

``load_policy`` reads every policy kind of ``POLICY_KINDS`` (shipped agents, baselines, run folders,
policy files); the policy file format itself is ``whipple_rl.policy_file`` (re-exported here).
``load_policy`` and ``export_policy`` import torch only when called; SHAP is imported only by
:func:`explain_policy`.
"""
from whipple_rl.evaluation.policies import (POLICY_KINDS, PRETRAINED_PATH, PRETRAINED_PROP_PATH, PolicyKind,
                                         PretrainedNotAvailableError, check_layout, load_policy, policy_kind,
                                         split_policy_list)
from whipple_rl.policy_file import (PolicyFormatError, TorchPolicy, export_policy, live_policy, load_policy_file,
                                    read_policy_metadata)


def explain_policy(*args, **kwargs):
    """SHAP explanation of a policy on the benchmark slalom: see :func:`whipple_rl.explain.shap_explain.explain_policy`."""
    from whipple_rl.explain.shap_explain import explain_policy as _explain

    return _explain(*args, **kwargs)


__all__ = [
    "POLICY_KINDS", "PRETRAINED_PATH", "PRETRAINED_PROP_PATH", "PolicyFormatError", "PolicyKind",
    "PretrainedNotAvailableError", "TorchPolicy", "check_layout", "explain_policy", "export_policy", "live_policy",
    "load_policy", "load_policy_file", "policy_kind", "read_policy_metadata", "split_policy_list",
]
