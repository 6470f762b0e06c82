"""What a Ray run ships with it: a checkpoint file of the submitting machine travels as bytes
and is written once per node; a packaged model (every node has it) or none is not shipped."""

from __future__ import annotations

import sys

import pytest

from lazytamp.server.ray_cluster import RayUnavailable, import_ray, ship_model, unpack_model


def test_a_local_checkpoint_is_shipped_and_unpacked(tmp_path):
    model = tmp_path / "mine.pt"
    model.write_bytes(b"weights " * 100)
    shipped = ship_model(str(model))
    assert shipped is not None and shipped.data == model.read_bytes()
    path = unpack_model(shipped)
    assert path != str(model) and open(path, "rb").read() == model.read_bytes()
    assert unpack_model(shipped) == path  # kept by its digest
    other = tmp_path / "other.pt"
    other.write_bytes(b"other")
    assert ship_model(str(other)).digest != shipped.digest


def test_packaged_missing_and_no_models_are_not_shipped(tmp_path):
    assert ship_model(None) is None
    assert ship_model("default") is None  # packaged: every node has it
    assert ship_model(str(tmp_path / "missing.pt")) is None  # the run says why


def test_ray_missing_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(RayUnavailable, match=r"pip install 'lazytamp\[ray\]'"):
        import_ray()
