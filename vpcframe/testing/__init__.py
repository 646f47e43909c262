"""Contract tests and fixtures for plugin authors (installed with vpcframe).

    from vpcframe.testing import check_strategy, make_poses

    def test_my_strategy_keeps_the_contract():
        check_strategy(MyStrategy, K=10, n_headings=2)

See ``docs/PLUGINS.md``. The checks raise ``AssertionError`` with a message naming the plugin,
the parameters and the generated input that broke the contract.
"""

from vpcframe.testing.fixtures import TRAJECTORIES, make_eval_context, make_poses, make_session

__all__ = ["TRAJECTORIES", "make_eval_context", "make_poses", "make_session"]
