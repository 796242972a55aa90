"""The catalog: open_sequence by name, prepare (canonical and pointer), the SFU split, fetch over loopback HTTP."""

from __future__ import annotations

import hashlib
import json
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from _datasets_fixtures import RangeServer, mean_index, write_euroc, write_sfu, write_video, zip_tree

from harness.catalog.fetch import download, fetch_dataset
from harness.catalog.info import catalog_status, dataset_info
from harness.catalog.named import CATALOG, CatalogEntry, open_sequence
from harness.catalog.prepare import prepare_dataset
from harness.datasets.catalog_entry import STRUCTURED_ENVIRONMENTS
from harness.errors import DatasetError, NetworkError
from harness.formats.calibration_yaml import write_calibration_yaml


@pytest.fixture()
def data_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "data"
    monkeypatch.setenv("HARNESS_DATA", str(root))
    return root


def test_catalog_entries_cover_table1() -> None:
    for name in (
        "sfu_forest",
        "sfu_road",
        "hillwood_ar",
        "hillwood_bebop",
        "bebop_indoor",
        "tum_mono_indoor",
        "tum_mono_outdoor",
        "kitti",
        "euroc",
        "unreal",
        "synthetic_forest",
        "synthetic_forest_calm",
        "synthetic_trail",
    ):
        e = CATALOG[name]
        assert e.source and e.fps > 0 and e.resolution[0] > 0
        if e.bring_your_own:
            assert e.how_to_get, name
    assert CATALOG["hillwood_ar"].resolution == (320, 240) and CATALOG["hillwood_ar"].fps == 15
    assert CATALOG["kitti"].resolution == (1241, 376) and CATALOG["tum_mono_indoor"].fps == 50
    from harness import synth

    assert {n for n, e in CATALOG.items() if e.format == "synthetic"} == set(synth.CATALOG_NAMES)


def test_every_entry_states_its_environment() -> None:
    assert all(e.environment for e in CATALOG.values())
    forests = {n for n, e in CATALOG.items() if e.environment == "forest"}
    assert {"sfu_forest", "hillwood_ar", "synthetic_forest", "synthetic_trail", "fomo"} <= forests
    structured = {n for n, e in CATALOG.items() if e.environment in STRUCTURED_ENVIRONMENTS}
    assert {"euroc", "tum_mono_indoor", "kitti", "tum_rgbd_fr1_xyz", "sfu_road", "synthetic_street"} <= structured
    assert not forests & structured
    assert CATALOG["unreal"].environment == "simulated_forest"
    assert "street walk between brick and plaster facades" in CATALOG["synthetic_street"].description
    with pytest.raises(ValueError, match="environment"):
        CatalogEntry(name="x", description="x", environment="jungle", format=None, source="x", fps=1,
                     resolution=(1, 1))


def test_synthetic_entries_are_described_from_their_generator_parameters() -> None:
    from harness.synth.embedded import catalog_params

    for name in ("synthetic_forest_calm", "synthetic_trail_return"):
        e, params = CATALOG[name], catalog_params(name)
        assert e.fps == params.fps and e.resolution == (params.camera.width, params.camera.height)
        assert f"preset '{params.preset}'" in e.description and f"{params.frames} frames" in e.description
    assert "25 m out and back, canopy-degraded GPS" in CATALOG["synthetic_trail_return"].description
    assert "without wind or light flicker" in CATALOG["synthetic_forest_calm"].description
    assert "without wind" not in CATALOG["synthetic_forest"].description


def test_unprepared_entry_says_how_to_get(data_root: Path) -> None:
    with pytest.raises(DatasetError, match="'sfu_forest' is not prepared") as exc:
        open_sequence("sfu_forest")
    assert "--split-s" in exc.value.hint
    info = dataset_info("kitti")
    assert not info.prepared and info.width == 1241 and "registering" in info.how_to_get
    assert {r.name: r.status for r in catalog_status()}["kitti"] == "not prepared"


def test_prepare_canonical_from_zip(data_root: Path, tmp_path: Path) -> None:
    src = write_euroc(tmp_path / "dl" / "V1_01_easy", n=4)
    archive = zip_tree(src, tmp_path / "V1_01_easy.zip")
    calls: list[tuple[int, int | None]] = []
    out = prepare_dataset("euroc", archive, lambda e: calls.append((e.done, e.total)))
    assert out == data_root / "euroc"
    assert (out / "images" / "000003.png").is_file() and (out / "groundtruth.tum").is_file()
    assert not (data_root / ".euroc.source").exists() and not (data_root / ".euroc.tmp").exists()
    assert calls[-1] == (4, 4)  # extraction (per member), then conversion (per frame)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["format"] == "euroc" and manifest["frames"] == 4
    seq = open_sequence("euroc")
    assert seq.name == "euroc" and len(seq) == 4
    assert seq.calibration.fx == 50.0 and seq.calibration.T_body_cam is not None
    assert np.allclose(seq.ground_truth.positions[:, 0], 0.1 * np.arange(4) + 0.1)  # T_BS lever arm applied
    assert [mean_index(f.image) for f in seq] == [0, 1, 2, 3]
    assert {r.name: r.status for r in catalog_status()}["euroc"] == "prepared"
    with pytest.raises(DatasetError, match="already prepared"):
        prepare_dataset("euroc", archive)


def test_prepare_link_and_template_calibration(data_root: Path, tmp_path: Path) -> None:
    video = write_video(tmp_path / "flight.mp4", n=6, fps=15.0)
    out = prepare_dataset("hillwood_ar", video, link=True)
    rec = json.loads((out / "pointer.json").read_text())
    assert rec["path"] == str(video) and rec["format"] == "video" and rec["frames"] == 6
    seq = open_sequence("hillwood_ar")
    assert len(seq) == 6
    # no calibration given: the user_supplied template (Table I: 320x240) replaces the placeholder and the
    # frame size check then tells the user that their video does not match it
    assert seq.calibration.user_supplied and seq.calibration.width == 320
    from harness.errors import CalibrationError

    with pytest.raises(CalibrationError, match="but the calibration is for 320x240"):
        next(iter(seq))
    assert {r.name: r.status for r in catalog_status()}["hillwood_ar"] == "linked"


def test_sfu_split(data_root: Path, tmp_path: Path) -> None:
    src = write_sfu(tmp_path / "dry-a", n=6)  # frames every 33.3 ms
    from harness.calibration import Calibration

    cal = Calibration(name="sfu mine", width=64, height=48, fx=50, fy=50, cx=31.5, cy=23.5, fps=30)
    cal_file = write_calibration_yaml(tmp_path / "sfu.yaml", cal)
    prepare_dataset("sfu_forest", src, split_s=0.07, calibration=cal_file)
    road, forest = open_sequence("sfu_road"), open_sequence("sfu_forest")
    assert list(road.source_indices) == [0, 1, 2] and list(forest.source_indices) == [3, 4, 5]
    assert forest.gps is not None and (data_root / "sfu_dry" / "gps.csv").is_file()
    assert list(open_sequence("sfu_forest", canopy_entry_s=0.1).source_indices) == [4, 5]
    assert open_sequence("sfu_road", crop="top-half").calibration.height == 24
    assert forest.calibration.name == "sfu mine"


def test_sfu_split_required(data_root: Path, tmp_path: Path) -> None:
    prepare_dataset("sfu_road", write_sfu(tmp_path / "dry-b", n=3), link=True)
    with pytest.raises(DatasetError, match="no split time") as exc:
        open_sequence("sfu_road")
    assert exc.value.field == "canopy_entry_s"


def test_synthetic_entry_is_generated_on_first_open_then_reused(
    data_root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The catalog generates a synthetic entry under the data root on first use (a 4-frame, 96x72 version of the
    entry, the real generator) and opens the same files afterwards."""
    from harness.synth import embedded as synth_catalog
    from harness.synth import make_params

    tiny = {"frames": 4, "fps": 10.0, "seed": 0, "camera": {"width": 96, "height": 72}, "motion": {"length_m": 1.0}}
    monkeypatch.setitem(synth_catalog._CATALOG, "synthetic_trail", ("trail", tiny))
    assert not (data_root / "synthetic_trail").exists()
    seq = open_sequence("synthetic_trail")
    path = data_root / "synthetic_trail"
    manifest = json.loads((path / "manifest.json").read_text())
    assert manifest["params"] == make_params("trail", **tiny).model_dump(mode="json")
    assert seq.name == "synthetic_trail" and len(seq) == 4
    assert (seq.calibration.width, seq.calibration.height) == (96, 72)
    np.testing.assert_allclose(seq.timestamps_s, [0.0, 0.1, 0.2, 0.3], atol=1e-9)
    assert seq.ground_truth is not None and len(seq.ground_truth) == 4
    images = [f.image for f in seq.frames()]
    assert all(img.shape[:2] == (72, 96) for img in images) and float(np.std(images[0])) > 1.0  # a rendered view
    stamp = (path / "images" / "000000.png").stat().st_mtime_ns
    again = open_sequence("synthetic_trail")
    assert len(again) == 4 and (path / "images" / "000000.png").stat().st_mtime_ns == stamp
    info = dataset_info("synthetic_trail")
    assert info.prepared and info.frames == 4 and info.format == "canonical" and info.width == 96


# -- fetch ------------------------------------------------------------------------------------------------------


def test_download_resume_after_drop(tmp_path: Path) -> None:
    payload = np.random.default_rng(0).bytes(3 * 1024 * 1024 + 17)
    digest = hashlib.sha256(payload).hexdigest()
    srv = RangeServer(payload, "blob.bin", drop_first_after=1024 * 1024)
    try:
        dest = tmp_path / "blob.bin"
        with pytest.raises(NetworkError, match="run the same command again to resume"):
            download(srv.url, dest, digest, timeout_s=5)
        part = tmp_path / "blob.bin.part"
        assert part.stat().st_size == 1024 * 1024
        seen = []
        download(srv.url, dest, digest, progress=lambda e: seen.append((e.done, e.total)), timeout_s=5)
        assert dest.read_bytes() == payload and not part.exists()
        assert srv.requests[-1][1] == f"bytes={1024 * 1024}-"  # resumed with a Range request
        assert seen[0][0] > 1024 * 1024 and seen[-1] == (len(payload), len(payload))
        assert (tmp_path / "blob.bin.sha256").read_text().startswith(digest)
    finally:
        srv.close()


def test_download_server_without_range_support(tmp_path: Path) -> None:
    payload = b"x" * 5000
    srv = RangeServer(payload, "f.bin", ranges=False)
    try:
        (tmp_path / "f.bin.part").write_bytes(b"garbage")
        download(srv.url, tmp_path / "f.bin", hashlib.sha256(payload).hexdigest(), timeout_s=5)
        assert (tmp_path / "f.bin").read_bytes() == payload  # restarted from zero, not appended
    finally:
        srv.close()


def test_download_checksum_mismatch(tmp_path: Path) -> None:
    srv = RangeServer(b"hello world", "f.bin")
    try:
        with pytest.raises(NetworkError, match="checksum mismatch") as exc:
            download(srv.url, tmp_path / "f.bin", "0" * 64, timeout_s=5)
        assert exc.value.field == "sha256" and exc.value.expected == "0" * 64
        assert not (tmp_path / "f.bin").exists() and not (tmp_path / "f.bin.part").exists()
    finally:
        srv.close()


def test_unreachable_host_fails_fast(tmp_path: Path) -> None:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens: connection refused
    with pytest.raises(NetworkError, match="cannot reach 127.0.0.1"):
        download(f"http://127.0.0.1:{port}/x.zip", tmp_path / "x.zip", timeout_s=1)
    silent = socket.socket()  # accepts connections (backlog) but never answers: the timeout must trigger
    silent.bind(("127.0.0.1", 0))
    silent.listen(1)
    try:
        t0 = time.monotonic()
        with pytest.raises(NetworkError, match="within 0.5 s"):
            download(f"http://127.0.0.1:{silent.getsockname()[1]}/x.zip", tmp_path / "x.zip", timeout_s=0.5)
        assert time.monotonic() - t0 < 5
    finally:
        silent.close()


def test_fetch_dataset_downloads_and_prepares(data_root: Path, tmp_path: Path) -> None:
    archive = zip_tree(write_euroc(tmp_path / "src" / "V1", n=3), tmp_path / "V1.zip")
    payload = archive.read_bytes()
    srv = RangeServer(payload, "V1.zip")
    try:
        entry = CatalogEntry(
            name="tiny_euroc",
            description="test",
            environment="structured_indoor",
            format="euroc",
            source="loopback",
            url=srv.url,
            sha256=hashlib.sha256(payload).hexdigest(),
            fps=20,
            resolution=(64, 48),
        )
        out = fetch_dataset(entry, timeout_s=5)
        assert out == data_root / "tiny_euroc" and (out / "times.txt").read_text().count("\n") == 3
        assert (data_root / "downloads" / "tiny_euroc" / "V1.zip").is_file()
    finally:
        srv.close()
    with pytest.raises(DatasetError, match="no download URL"):
        fetch_dataset("kitti")


def test_prepare_tum_mono_keeps_photometric_files(data_root: Path, tmp_path: Path) -> None:
    from _datasets_fixtures import write_tum_mono

    src = write_tum_mono(tmp_path / "sequence_01", n=4, zipped=True)
    out = prepare_dataset("tum_mono_indoor", src)
    seq = open_sequence("tum_mono_indoor")
    assert set(seq.extras) == {"camera_txt", "pcalib", "vignette", "exposure_times"}
    assert (out / "exposure_times.txt").read_text() == (src / "times.txt").read_text()
    assert seq.calibration.distortion.value == "fov" and np.allclose(seq.timestamps_s, 1.5 + 0.02 * np.arange(4))


def test_prepare_skip_unreadable(data_root: Path, tmp_path: Path) -> None:
    from _datasets_fixtures import write_image_folder

    write_image_folder(tmp_path / "render", n=5, names="ns")
    bad = sorted((tmp_path / "render").iterdir())[1]
    bad.write_bytes(b"\x89PNG broken")
    from harness.calibration import Calibration
    from harness.errors import CalibrationError, FrameReadError

    with pytest.raises(CalibrationError, match="image is 64x48 but the calibration is for 640x480"):
        prepare_dataset("unreal", tmp_path / "render")  # the Table I template does not fit these renders
    cal = Calibration(name="render cam", width=64, height=48, fx=40, fy=40, cx=31.5, cy=23.5, fps=30)
    with pytest.raises(FrameReadError, match="cannot be read"):
        prepare_dataset("unreal", tmp_path / "render", calibration=cal)
    assert not (data_root / "unreal").exists() and not (data_root / ".unreal.tmp").exists()  # nothing half-written
    out = prepare_dataset("unreal", tmp_path / "render", calibration=cal, skip_unreadable=True)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["frames"] == 4 and manifest["skipped_unreadable"] == 1
    assert len(open_sequence("unreal")) == 4


def test_entries_with_several_sequences(data_root: Path, tmp_path: Path) -> None:
    from _datasets_fixtures import write_kitti

    a = write_kitti(tmp_path / "a")
    prepare_dataset("kitti", a, sequence="04", link=True)
    assert len(open_sequence("kitti")) == 5  # the only sequence
    assert open_sequence("kitti").name == "kitti:04"
    b = write_kitti(tmp_path / "b", n=3)
    prepare_dataset("kitti", b, sequence="07")
    with pytest.raises(DatasetError, match="holds 2 prepared sequences") as exc:
        open_sequence("kitti")
    assert exc.value.expected == "kitti:04, kitti:07"
    assert len(open_sequence("kitti:07")) == 3 and open_sequence("kitti:07").ground_truth is not None
    assert {r.name: r.status for r in catalog_status()}["kitti"] == "2 sequences: 04, 07"
    with pytest.raises(DatasetError, match="'kitti:99' is not prepared"):
        open_sequence("kitti:99")
    with pytest.raises(DatasetError, match="already holds prepared sequences"):
        prepare_dataset("kitti", a)
    with pytest.raises(DatasetError, match="invalid sequence name"):
        prepare_dataset("kitti", a, sequence="../x")
    info = dataset_info("kitti:07")
    assert info.frames == 3 and info.name == "kitti:07"


def test_prepare_link_real_euroc(data_root: Path, shared_dir: Path) -> None:
    src = shared_dir / "data" / "euroc_v101_micro"
    prepare_dataset("euroc", src, link=True)
    seq = open_sequence("euroc")
    assert len(seq) == 95 and seq.calibration.fx == 458.654 and len(seq.ground_truth) == 2895
    info = dataset_info("euroc")
    assert info.format == "euroc" and info.path == str(src.resolve()) and info.frames == 95


def test_prepare_detected_format_from_tar(data_root: Path, tmp_path: Path) -> None:
    import tarfile

    from _datasets_fixtures import write_image_folder

    write_image_folder(tmp_path / "render_01", n=3, names="ns")
    archive = tmp_path / "render_01.tgz"
    with tarfile.open(archive, "w:gz") as tf:
        tf.add(tmp_path / "render_01", arcname="render_01")
    from harness.calibration import Calibration

    cal = Calibration(name="render cam", width=64, height=48, fx=40, fy=40, cx=31.5, cy=23.5, fps=30)
    out = prepare_dataset("unreal", archive, calibration=cal, sequence="render_01")
    assert json.loads((out / "manifest.json").read_text())["format"] == "image_folder"
    assert len(open_sequence("unreal:render_01")) == 3
