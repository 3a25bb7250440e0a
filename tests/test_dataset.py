import json

import numpy as np
import pytest

from hairsketch.dataset import build as build_mod
from hairsketch.dataset.build import BuildConfig, DatasetError, build_dataset, plan_styles, split_of
from hairsketch.dataset.reader import Dataset, dataset_stats, format_stats, sample_picture
from hairsketch.dataset.samples import SampleConfig

TINY = BuildConfig(
    styles=3, scale="half", n_strands=300, n_vertices=30, styles_per_shard=1, sample=SampleConfig(views=2)
)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds")
    build_dataset(out, TINY, workers=1, progress=False)
    return out


def test_samples_have_the_documented_arrays(built):
    ds = Dataset(built)
    assert len(ds) == 6
    s = ds[1]
    assert s["orientation"].shape == (2, 128, 128) and s["sketch"].shape == (2, 128, 128)
    assert s["mask"].dtype == np.bool_ and s["mask"].any()
    assert s["field"].shape == (3, 48, 64, 64)
    assert s["depth"].max() <= 1 and (s["depth"] > 0).any()
    # traced sketches lie on hair: traced strokes inside the mask (their vertices are; a
    # diagonal step between two mask pixels may cut a corner pixel)
    on = np.any(s["sketch_traced"] != 0, axis=0)
    assert on.any() and on[s["mask"]].sum() >= 0.99 * on.sum()
    assert s["sketch_mask"].dtype == np.bool_ and s["sketch_mask"].any()
    kinds = [ds[i]["record"]["sketch_kind"] for i in range(len(ds))]
    assert set(kinds) <= {"traced", "hand", "partial"}
    for i in range(len(ds)):
        r = ds[i]
        if r["record"]["sketch_kind"] == "traced":
            np.testing.assert_array_equal(r["sketch"], r["sketch_traced"])
            np.testing.assert_array_equal(r["sketch_mask"], r["mask"])
    assert s["record"]["view_index"] == 1 and ds[0]["record"]["view"] == {
        "yaw": 0.0,
        "pitch": 0.0,
        "roll": 0.0,
    }
    with pytest.raises(IndexError):
        ds[6]


def test_build_is_reproducible_and_resumes(built, tmp_path):
    out = tmp_path / "again"
    calls = []
    real = build_mod.build_shard

    def flaky(o, j, styles, config):
        calls.append(j)
        if j == 1 and calls.count(1) == 1:
            raise KeyboardInterrupt  # stopped mid-build
        return real(o, j, styles, config)

    build_mod.build_shard = flaky
    try:
        with pytest.raises(KeyboardInterrupt):
            build_dataset(out, TINY, workers=1, progress=False)
        assert (out / "shard_00000.json").exists() and not (out / "shard_00001.json").exists()
        assert not list(out.glob(".*tmp"))  # nothing half-written
        m = build_dataset(out, TINY, workers=1, progress=False)
    finally:
        build_mod.build_shard = real
    assert calls == [0, 1, 1, 2]  # shard 0 was not rebuilt
    assert m["complete"] and len(m["samples"]) == 6
    for name in ("shard_00000.npz", "shard_00002.npz"):
        a, b = np.load(built / name), np.load(out / name)
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])


def test_other_settings_in_the_same_folder_are_refused(built):
    with pytest.raises(DatasetError, match="other settings"):
        build_dataset(built, BuildConfig(**{**TINY.to_dict(), "seed": 5, "sample": SampleConfig(views=2)}))


def test_splits_are_by_style_and_fixed():
    plan = plan_styles(BuildConfig(styles=660))
    by_style = {p["style"]: p["split"] for p in plan}
    n_test = sum(s == "test" for s in by_style.values())
    assert 0.09 <= n_test / 660 <= 0.11, n_test
    families = {p["family"] for p in plan if p["split"] == "test"}
    assert len(families) == len({p["family"] for p in plan})  # every family is tested
    assert [split_of(k) for k in range(20)].count("test") == 2
    assert plan_styles(BuildConfig(styles=660)) == plan


def test_stats_and_picture(built):
    st = dataset_stats(built)
    assert st["samples"] == 6 and st["styles"] == 3
    text = format_stats(st)
    assert "family" in text and "occupancy" in text
    img = sample_picture(Dataset(built)[0], scale=1)
    assert img.ndim == 3 and img.shape[2] == 3 and img.std() > 5


def test_from_data_builds_from_usc_files(tmp_path):
    from hairsketch.strands.io import write_data
    from hairsketch.strands.styles import generate_style

    src = tmp_path / "usc"
    src.mkdir()
    for k, fam in enumerate(["bob", "long_straight"]):
        strands, _ = generate_style(fam, k, 300, 30)
        write_data(src / f"strands{k:05d}.data", strands)
    cfg = BuildConfig(
        styles=0, scale="half", from_data=str(src), styles_per_shard=2, sample=SampleConfig(views=2)
    )
    m = build_dataset(tmp_path / "ds", cfg, workers=1, progress=False)
    assert len(m["samples"]) == 4 and {s["family"] for s in m["samples"]} == {"usc"}
    assert json.loads((tmp_path / "ds" / "manifest.json").read_text())["complete"]
    assert Dataset(tmp_path / "ds")[2]["mask"].any()
    with pytest.raises(DatasetError, match="no .data files"):
        plan_styles(BuildConfig(from_data=str(tmp_path)))


def test_data_show_errors_are_one_clear_line(built, tmp_path, capsys):
    from hairsketch.cli import main

    assert main(["data", "show", str(built), "--index", "99", "-o", str(tmp_path / "x.png")]) == 2
    assert "out of range" in capsys.readouterr().err
    assert main(["data", "stats", str(tmp_path)]) == 2
    assert "not a hairsketch dataset" in capsys.readouterr().err
    assert main(["data", "show", str(built), "--index", "3", "-o", str(tmp_path / "ok.png")]) == 0


def test_dataset_v2_reads_back_and_v1_datasets_still_read(built, tmp_path):
    # v2 (the default): the manifest says so, every record has a kind and a yaw bucket
    ds = Dataset(built)
    assert ds.manifest["dataset_version"] == 2 and ds.manifest["config"]["version"] == 2
    assert all(r["yaw_bucket"] in ("front", "side", "back") for r in ds.records)
    assert {p["family"] for p in ds.manifest["styles"]} <= set(
        __import__("hairsketch.strands.styles", fromlist=["FAMILIES"]).FAMILIES
    )
    # v1: the preset rebuilds the old arrays only; a manifest from before versions reads as v1
    v1 = BuildConfig.preset(1, styles=2, scale="half", n_strands=300, n_vertices=30, styles_per_shard=1,
                            sample={"views": 2})  # fmt: skip
    out = tmp_path / "v1"
    build_dataset(out, v1, workers=1, progress=False)
    with np.load(out / "shard_00000.npz") as z:
        assert set(z.files) == {"orientation", "mask", "depth", "sketch", "sketch_random", "field"}
    m = json.loads((out / "manifest.json").read_text())
    for key in ("version",):
        m["config"].pop(key)  # as a manifest written before dataset versions
    for key in ("yaw_weights", "hand_share"):
        m["config"]["sample"].pop(key)
    m.pop("dataset_version")
    (out / "manifest.json").write_text(json.dumps(m))
    old = Dataset(out)
    assert len(old) == 4 and old[1]["record"]["sketch_kind"] == "traced"
    np.testing.assert_array_equal(old[1]["sketch_mask"], old[1]["mask"])
    np.testing.assert_array_equal(old[1]["sketch_traced"], old[1]["sketch"])
    assert abs(old[1]["record"]["view"]["yaw"]) <= 30.0
    assert BuildConfig.from_dict(m["config"]) == v1  # the same settings: the old folder resumes
    build_dataset(out, v1, workers=1, progress=False)
    from hairsketch.training.data import load_split

    a = load_split(out, "train", ("sketch_mask", "mask"))
    np.testing.assert_array_equal(a["sketch_mask"], a["mask"])
    assert set(a["sketch_kind"]) == {"traced"}


def test_v1_plan_is_the_old_round_robin():
    plan = plan_styles(BuildConfig.preset(1, styles=40))
    from hairsketch.strands.styles.families_v2 import V1_FAMILIES

    names = sorted(V1_FAMILIES)
    assert [p["family"] for p in plan] == [names[i % len(names)] for i in range(40)]
    assert [p["split"] for p in plan] == [split_of(i // len(names), i % len(names)) for i in range(40)]
