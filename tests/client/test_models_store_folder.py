"""`unopush models list|show --store DIR`: a store folder read without a service, with the check."""

import json
import subprocess

import numpy as np
import pytest
from unopush.core.gp import PushModels
from unopush.core.synthetic import analytic_push_dataset
from unopush.protocol import ModelSummary
from unopush.service.model_store import ModelStore

from tests.support.processes import BIN


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    root = tmp_path_factory.mktemp("store")
    models = PushModels().fit(analytic_push_dataset(10, np.random.default_rng(1)), rng=np.random.default_rng(0))
    ModelStore(root).save("smooth", models.to_dict(), ModelSummary(name="smooth", object="X", pushes=10))
    return root


def _models(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "unopush"), "models", *args], capture_output=True, text=True, timeout=60)


def test_show_reads_the_folder_and_checks_the_model(store):
    shown = _models("show", "smooth", "--store", str(store), "--json")
    assert shown.returncode == 0, shown.stderr
    detail = json.loads(shown.stdout.strip().splitlines()[-1])
    assert detail["summary"]["name"] == "smooth" and detail["summary"]["checksum"].startswith("sha256:")
    assert detail["check"]["directions"] == 16 and detail["check"]["wrong"] == 0  # a smooth response agrees
    assert detail["check"]["median_deg"] < 20.0
    human = _models("show", "smooth", "--store", str(store))
    assert "inverse check: Gamma(Gamma^-1(g)) misses the wished direction by" in human.stdout


def test_list_reads_the_folder(store):
    listed = _models("list", "--store", str(store), "--json")
    assert listed.returncode == 0, listed.stderr
    assert [m["name"] for m in json.loads(listed.stdout.strip().splitlines()[-1])["models"]] == ["smooth"]


def test_unknown_names_folders_and_rm_are_refused(store, tmp_path):
    missing = _models("show", "nope", "--store", str(store), "--json")
    assert missing.returncode == 1 and "nope" in json.loads(missing.stdout.strip().splitlines()[-1])["error"]
    nowhere = _models("show", "smooth", "--store", str(tmp_path / "absent"), "--json")
    assert nowhere.returncode == 1 and "no model store folder" in nowhere.stdout
    refused = _models("rm", "smooth", "--store", str(store))
    assert refused.returncode == 2 and "--store only reads" in refused.stderr
    assert (store / "smooth.json").exists()  # nothing removed
