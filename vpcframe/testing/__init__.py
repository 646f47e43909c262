"""Contract tests and fixtures for plugin authors (installed with vpcframe).

    from vpcframe.testing import check_entry_point, check_strategy, make_poses

    def test_my_strategy_keeps_the_contract():
        check_strategy(MyStrategy, K=10, n_headings=2)

    def test_my_strategy_is_registered():
        assert check_entry_point("strategy", "mine") is MyStrategy

See ``docs/PLUGINS.md``. The checks raise ``AssertionError`` with a message naming the plugin,
the parameters and the generated input that broke the contract.
"""

from typing import Any

from vpcframe.testing.console import console_script
from vpcframe.testing.contract_checks import check_dataset, check_metric, check_strategy, parameter_variants
from vpcframe.testing.entry_point import check_entry_point, create_plugin
from vpcframe.testing.fixtures import TRAJECTORIES, make_eval_context, make_poses, make_session


def check_extractor(cls: type, name: str = "extractor_under_test", batch: int = 3, **params: Any) -> int:
    """See :func:`vpcframe.testing.extractor_check.check_extractor` (imported on call: torch)."""
    from vpcframe.testing.extractor_check import check_extractor as check

    return check(cls, name, batch, **params)


__all__ = ["TRAJECTORIES", "check_dataset", "check_entry_point", "check_extractor", "check_metric",
           "check_strategy", "console_script", "create_plugin", "make_eval_context", "make_poses",
           "make_session", "parameter_variants"]
