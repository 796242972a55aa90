"""Generators of small datasets in every supported layout, for the datasets tests (imported explicitly)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import cv2
import numpy as np

W, H = 64, 48


def frame(i: int, w: int = W, h: int = H, colour: bool = True) -> np.ndarray:
    """A textured frame whose content encodes ``i`` (mean grey level = 20 + 10 i, up to 25 frames)."""
    rng = np.random.default_rng(i)
    base = 20 + 10 * (i % 23)
    img = np.clip(base + rng.integers(-8, 9, (h, w)), 0, 255).astype(np.uint8)
    return cv2.merge([img, img, img]) if colour else img


def mean_index(img: np.ndarray) -> int:
    """Recover the frame index from the mean grey level of a generated frame."""
    return int(round((float(np.mean(img)) - 20) / 10))


def write_video(path: Path, n: int = 10, fps: float = 25.0, fourcc: str = "mp4v", w: int = W, h: int = H) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
    assert writer.isOpened()
    for i in range(n):
        writer.write(frame(i, w, h))
    writer.release()
    return path


def write_image_folder(path: Path, n: int = 5, names: str = "index", ext: str = ".png") -> list[float]:
    path.mkdir(parents=True, exist_ok=True)
    t = [1_600_000_000.0 + 0.1 * i for i in range(n)]
    for i in range(n):
        name = f"{int(round(t[i] * 1e9))}" if names == "ns" else f"{i:06d}"
        cv2.imwrite(str(path / f"{name}{ext}"), frame(i, colour=False))
    return t


def write_kitti(root: Path, n: int = 5) -> Path:
    seq = root / "sequences" / "04"
    (seq / "image_0").mkdir(parents=True)
    for i in range(n):
        cv2.imwrite(str(seq / "image_0" / f"{i:06d}.png"), frame(i, colour=False))
    (seq / "times.txt").write_text("".join(f"{0.103 * i:e}\n" for i in range(n)))
    p0 = (  # KITTI's P0 layout, intrinsics for the W x H frames (the principal point must lie inside the image)
        "7.070912e+01 0.000000e+00 3.101887e+01 0.000000e+00 0.000000e+00 7.070912e+01 2.331104e+01 0.000000e+00 "
        "0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00"
    )
    (seq / "calib.txt").write_text(f"P0: {p0}\nP1: {p0}\nP2: {p0}\nP3: {p0}\nTr: {p0}\n")
    (root / "poses").mkdir()
    (root / "poses" / "04.txt").write_text("".join(f"1 0 0 {0.1 * i} 0 1 0 0 0 0 1 {0.5 * i}\n" for i in range(n)))
    return seq


def write_tum_mono(root: Path, n: int = 5, zipped: bool = True) -> Path:
    root.mkdir(parents=True)
    if zipped:
        with zipfile.ZipFile(root / "images.zip", "w") as zf:
            for i in range(n):
                ok, buf = cv2.imencode(".jpg", frame(i, colour=False))
                zf.writestr(f"{i:05d}.jpg", buf.tobytes())
    else:
        (root / "images").mkdir()
        for i in range(n):
            cv2.imwrite(str(root / "images" / f"{i:05d}.jpg"), frame(i, colour=False))
    (root / "times.txt").write_text("".join(f"{i:05d} {1.5 + 0.02 * i:.6f} {10.0 + i:.3f}\n" for i in range(n)))
    (root / "camera.txt").write_text(f"0.535719 0.669567 0.493249 0.500409 0.897966\n{W} {H}\ncrop\n{W} {H}\n")
    (root / "pcalib.txt").write_text(" ".join(str(v) for v in range(256)) + "\n")
    cv2.imwrite(str(root / "vignette.png"), np.full((H, W), 65535, np.uint16))
    return root


def write_tum_rgbd(root: Path, n: int = 5) -> Path:
    (root / "rgb").mkdir(parents=True)
    lines = ["# color images", "# file: 'rgbd_dataset_freiburg1_xyz.bag'", "# timestamp filename"]
    gt = ["# ground truth trajectory", "# file: 'x.bag'", "# timestamp tx ty tz qx qy qz qw"]
    for i in range(n):
        t = 1305031102.175304 + 0.033 * i
        cv2.imwrite(str(root / "rgb" / f"{t:.6f}.png"), frame(i, 640, 480))
        lines.append(f"{t:.6f} rgb/{t:.6f}.png")
        gt.append(f"{t:.4f} {0.01 * i} 0 0 0 0 0 1")
    (root / "rgb.txt").write_text("\n".join(lines) + "\n")
    (root / "groundtruth.txt").write_text("\n".join(gt) + "\n")
    return root


def write_sfu(root: Path, n: int = 6) -> Path:
    cam = root / "camera_stereo_left"
    cam.mkdir(parents=True)
    t0 = 1_400_000_000_000_000_000
    for i in range(n):
        cv2.imwrite(str(cam / f"{t0 + i * 33_333_333}.jpg"), frame(i))
    rows = ["timestamp,latitude,longitude,altitude,status"]
    rows += [f"{t0 + i * 200_000_000},49.27{i},-122.91{i},300.{i},0" for i in range(4)]
    (root / "navsat_fix-dry-a.csv").write_text("\n".join(rows) + "\n")
    return root


def _image_msg(types, store, i: int, t_ns: int, compressed: bool):
    Header, Time = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    header = (
        Header(seq=i, stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id="cam")
        if "seq" in Header.__dataclass_fields__
        else Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id="cam")
    )
    img = frame(i)
    if compressed:
        ok, buf = cv2.imencode(".png", img)
        return types["sensor_msgs/msg/CompressedImage"](header=header, format="png", data=buf.reshape(-1))
    rgb = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return types["sensor_msgs/msg/Image"](
        header=header, height=H, width=W, encoding="rgb8", is_bigendian=0, step=W * 3, data=rgb.reshape(-1)
    )


def _navsat_msg(types, k: int, t_ns: int):
    Header, Time = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    kw = dict(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id="gps")
    header = Header(seq=k, **kw) if "seq" in Header.__dataclass_fields__ else Header(**kw)
    status = types["sensor_msgs/msg/NavSatStatus"](status=0, service=1)
    cov = np.zeros(9)
    cov[0] = cov[4] = 4.0
    return types["sensor_msgs/msg/NavSatFix"](
        header=header,
        status=status,
        latitude=49.0 + k * 1e-5,
        longitude=-122.0,
        altitude=300.0,
        position_covariance=cov,
        position_covariance_type=2,
    )


def write_bag(
    path: Path, ros2: bool, n: int = 6, compressed: bool = False, extra_topic: bool = False, zero_stamps: bool = False
) -> Path:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types = store.types
    serialize = store.serialize_cdr if ros2 else store.serialize_ros1
    if ros2:
        from rosbags.rosbag2 import Writer

        writer = Writer(path, version=9)
    else:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    img_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    t0 = 1_700_000_000_000_000_000
    with writer:
        topic = "/cam0/image_raw/compressed" if compressed else "/cam0/image_raw"
        conn = writer.add_connection(topic, img_type, typestore=store)
        gps = writer.add_connection("/navsat/fix", "sensor_msgs/msg/NavSatFix", typestore=store)
        other = writer.add_connection("/cam1/image_raw", img_type, typestore=store) if extra_topic else None
        for i in range(n):
            t = t0 + i * 50_000_000
            msg = _image_msg(types, store, i, 0 if zero_stamps else t + 1000, compressed)
            writer.write(conn, t + 5_000_000, serialize(msg, img_type))
            if other is not None and i < 2:
                writer.write(other, t + 6_000_000, serialize(_image_msg(types, store, 20, t, compressed), img_type))
            if i % 2 == 0:
                writer.write(gps, t, serialize(_navsat_msg(types, i // 2, t), "sensor_msgs/msg/NavSatFix"))
    return path


def write_euroc(root: Path, n: int = 4) -> Path:
    """A tiny EuRoC/ASL sequence (W x H frames) with state ground truth."""
    cam = root / "mav0" / "cam0"
    (cam / "data").mkdir(parents=True)
    t0 = 1_403_715_273_262_142_976
    rows = ["#timestamp [ns],filename"]
    for i in range(n):
        t = t0 + i * 50_000_000
        cv2.imwrite(str(cam / "data" / f"{t}.png"), frame(i, colour=False))
        rows.append(f"{t},{t}.png")
    (cam / "data.csv").write_text("\n".join(rows) + "\n")
    (cam / "sensor.yaml").write_text(
        "%YAML:1.0\nsensor_type: camera\ncomment: tiny\nT_BS:\n  cols: 4\n  rows: 4\n"
        "  data: [1.0, 0.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
        f"rate_hz: 20\nresolution: [{W}, {H}]\ncamera_model: pinhole\nintrinsics: [50.0, 50.0, 31.5, 23.5]\n"
        "distortion_model: radial-tangential\ndistortion_coefficients: [0.01, 0.0, 0.0, 0.0]\n"
    )
    gt = root / "mav0" / "state_groundtruth_estimate0"
    gt.mkdir()
    (gt / "data.csv").write_text(
        "#timestamp,px,py,pz,qw,qx,qy,qz\n"
        + "".join(f"{t0 + i * 50_000_000},{0.1 * i},0,0,1,0,0,0\n" for i in range(n))
    )
    return root


def zip_tree(folder: Path, archive: Path) -> Path:
    with zipfile.ZipFile(archive, "w") as zf:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(folder.parent))
    return archive


class RangeServer:
    """A loopback HTTP server for one file with HTTP Range support; optionally drops the first response halfway."""

    def __init__(self, payload: bytes, name: str, drop_first_after: int | None = None, ranges: bool = True):
        import http.server
        import threading

        self.payload, self.name, self.requests = payload, name, []
        server = self
        state = {"dropped": drop_first_after is None}

        class Handler(http.server.BaseHTTPRequestHandler):
            def log_message(self, *args) -> None:  # keep test output quiet
                pass

            def do_GET(self) -> None:
                server.requests.append((self.path, self.headers.get("Range")))
                if self.path.rsplit("/", 1)[-1] != server.name:
                    self.send_error(404)
                    return
                start = 0
                rng = self.headers.get("Range")
                if ranges and rng and rng.startswith("bytes="):
                    start = int(rng[6:].split("-")[0])
                    if start >= len(server.payload):
                        self.send_response(416)
                        self.end_headers()
                        return
                    self.send_response(206)
                    self.send_header("Content-Range", f"bytes {start}-{len(server.payload) - 1}/{len(server.payload)}")
                else:
                    self.send_response(200)
                body = server.payload[start:]
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                if not state["dropped"]:
                    state["dropped"] = True
                    self.wfile.write(body[:drop_first_after])
                    self.wfile.flush()
                    self.close_connection = True
                    return
                self.wfile.write(body)

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()
        self.base = f"http://127.0.0.1:{self.httpd.server_address[1]}"

    @property
    def url(self) -> str:
        return f"{self.base}/{self.name}"

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


def write_vfr_video(path: Path, pts_ms: list[int]) -> Path:
    """A variable-frame-rate MJPEG .mkv with explicit presentation times (needs PyAV, a test-only dependency)."""
    import fractions

    import av

    with av.open(str(path), "w") as out:
        st = out.add_stream("mjpeg", rate=30)
        st.width, st.height, st.pix_fmt = W, H, "yuvj420p"
        st.codec_context.time_base = fractions.Fraction(1, 1000)
        for i, p in enumerate(pts_ms):
            vf = av.VideoFrame.from_ndarray(frame(i), format="bgr24")
            vf.pts, vf.time_base = p, fractions.Fraction(1, 1000)
            for pkt in st.encode(vf):
                out.mux(pkt)
        for pkt in st.encode():
            out.mux(pkt)
    return path


def write_mono8_bag_with_camera_info(path: Path, n: int = 3) -> Path:
    """A ROS1 bag as the EuRoC bags are: mono8 /cam0/image_raw, plus a /cam0/camera_info (plumb_bob)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    t0 = 1_403_715_273_262_142_976
    with Writer(path) as writer:
        img_c = writer.add_connection("/cam0/image_raw", "sensor_msgs/msg/Image", typestore=store)
        info_c = writer.add_connection("/cam0/camera_info", "sensor_msgs/msg/CameraInfo", typestore=store)
        for i in range(n):
            t = t0 + i * 50_000_000
            stamp = T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
            header = T["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="cam0")
            grey = frame(i, colour=False)
            img = T["sensor_msgs/msg/Image"](header=header, height=H, width=W, encoding="mono8", is_bigendian=0,
                                             step=W, data=grey.reshape(-1))
            writer.write(img_c, t, store.serialize_ros1(img, "sensor_msgs/msg/Image"))
            roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
            info = T["sensor_msgs/msg/CameraInfo"](
                header=header, height=H, width=W, distortion_model="plumb_bob",
                D=np.array([-0.28, 0.07, 0.0002, 0.00002, 0.0]),
                K=np.array([50.0, 0, 31.5, 0, 51.0, 23.5, 0, 0, 1]), R=np.eye(3).reshape(-1),
                P=np.array([50.0, 0, 31.5, 0, 0, 51.0, 23.5, 0, 0, 0, 1, 0]), binning_x=0, binning_y=0, roi=roi,
            )
            writer.write(info_c, t, store.serialize_ros1(info, "sensor_msgs/msg/CameraInfo"))
    return path
