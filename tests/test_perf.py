"""`robomaze perf` collects every benchmark's JSON and reports failures, never zeros."""

import argparse
import json

from robomaze.bench.perf import perf


def test_perf_collects_json_and_reports_failures(tmp_path, monkeypatch, capsys):
    scripts = tmp_path / "scripts"
    scripts.mkdir()
    (scripts / "bench_ok.py").write_text('import json; print("noise"); print(json.dumps({"sps": 5, "peer": "missing"}))\n')
    (scripts / "bench_broken.py").write_text('import sys; sys.exit("peer crashed")\n')
    monkeypatch.chdir(tmp_path)
    code = perf(argparse.Namespace(json=True, only="*"))
    report = json.loads(capsys.readouterr().out)
    assert code == 1
    assert report["ok"]["sps"] == 5 and report["ok"]["peer"] == "missing"
    assert report["broken"]["error"] == "peer crashed" and "sps" not in report["broken"]
    assert perf(argparse.Namespace(json=True, only="ok")) == 0
