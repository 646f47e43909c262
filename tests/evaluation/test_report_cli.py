from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient

from vpcframe.cli.report_cmd import main


def test_cli_reports_a_parent_run_into_the_default_folder(mlflow_store, tmp_path, monkeypatch,
                                                          capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", mlflow_store.uri)
    assert main(["--parent-run", mlflow_store.parent_id, "--no-plots", "--no-log"]) == 0
    out = capsys.readouterr().out
    client = MlflowClient(mlflow_store.uri)
    for run_id in mlflow_store.child_ids:
        run = client.get_run(run_id)
        assert f"{100 * run.data.metrics['test/sr_top5']:.1f}%" in out
        assert run.info.run_name in out
    folder = tmp_path / "outputs" / "report" / mlflow_store.parent_id
    assert (folder / "report.md").read_text().strip() in out
    assert (folder / "report.csv").is_file()


def test_cli_group_by_and_explicit_uri(mlflow_store, tmp_path, capsys):
    code = main(["--tracking-uri", mlflow_store.uri, "--experiment", "seeds",
                 "--group-by", "strategy", "--out", str(tmp_path), "--no-plots"])
    assert code == 0
    out = capsys.readouterr().out
    assert "| runs |" in out.replace("  ", " ") or " runs " in out
    assert "0,1,2" in out


def test_cli_errors(mlflow_store, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.chdir(tmp_path)
    assert main([]) == 2
    assert "no MLflow database at" in capsys.readouterr().err
    assert main(["--tracking-uri", mlflow_store.uri, "--experiment", "nope"]) == 2
    err = capsys.readouterr().err
    assert "no MLflow experiment named 'nope'" in err and "'vpcframe'" in err
    with pytest.raises(SystemExit) as exc:
        main(["--group-by", "strategy,colour"])
    assert exc.value.code == 2
    assert "--group-by must be a list of" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--experiment", "a", "--parent-run", "b"])
