"""plenoptic.images: image and depth-map reading/writing, checks against a camera, bad input."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from plenoptic.images import (
    LUMINANCE_WEIGHTS,
    DepthMapError,
    ImageReadError,
    ImageWriteError,
    check_depth_map,
    read_depth_map,
    read_image,
    sidecar_path,
    write_depth_map,
    write_image,
)
from plenoptic.projection import default_camera


def _rgb16_png_bytes(a: np.ndarray) -> bytes:
    """A minimal 16-bit RGB PNG (Pillow cannot write one) — test data only."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    h, w, _ = a.shape
    raw = b"".join(b"\x00" + a[i].astype(">u2").tobytes() for i in range(h))
    ihdr = struct.pack(">IIBBBBB", w, h, 16, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


@pytest.mark.parametrize(
    ("suffix", "bits", "rgb"),
    [(".png", 8, False), (".png", 8, True), (".png", 16, False), (".tif", 16, True), (".tif", 8, False)],
)
def test_image_round_trip_and_luminance(tmp_path, suffix, bits, rgb):
    rng = np.random.default_rng(1)
    top = 2**bits - 1
    shape = (7, 9, 3) if rgb else (7, 9)
    a = rng.integers(0, top + 1, size=shape).astype(np.uint8 if bits == 8 else np.uint16)
    p = write_image(tmp_path / f"im{suffix}", a, bit_depth=bits)
    im = read_image(p)
    assert im.bit_depth == bits and im.channels == (3 if rgb else 1) and im.shape == (7, 9)
    # BT.709 luminance re-derived by hand from the stored channels
    expect = a[..., 0] * 0.2126 + a[..., 1] * 0.7152 + a[..., 2] * 0.0722 if rgb else a.astype(float)
    np.testing.assert_allclose(im.luminance, expect, rtol=0, atol=1e-9)  # float64 arithmetic only
    assert im.normalised.max() <= 1.0


def test_pure_colours_luminance(tmp_path):
    a = np.zeros((1, 3, 3), np.uint8)
    a[0, 0, 0] = a[0, 1, 1] = a[0, 2, 2] = 255
    im = read_image(write_image(tmp_path / "rgb.png", a))
    np.testing.assert_allclose(im.luminance[0], 255 * np.array(LUMINANCE_WEIGHTS), atol=1e-12)  # exact weights


def test_16bit_rgb_png_is_refused_not_truncated(tmp_path):
    p = tmp_path / "rgb16.png"
    p.write_bytes(_rgb16_png_bytes(np.full((4, 5, 3), 40000, np.uint16)))
    with pytest.raises(ImageReadError, match="16-bit RGB PNG") as exc:
        read_image(p)
    assert exc.value.path == p


def test_write_image_refuses_bad_values_and_overwrite(tmp_path):
    with pytest.raises(ImageWriteError, match=r"\[0, 255\]"):
        write_image(tmp_path / "a.png", np.full((2, 2), 300.0))
    with pytest.raises(ImageWriteError, match="16-bit RGB"):
        write_image(tmp_path / "a.png", np.zeros((2, 2, 3), np.uint16), bit_depth=16)
    p = write_image(tmp_path / "b.png", np.zeros((2, 2), np.uint8))
    with pytest.raises(FileExistsError):
        write_image(p, np.zeros((2, 2), np.uint8))


@pytest.mark.parametrize("content", [b"", b"not an image at all", None])
@pytest.mark.parametrize("suffix", [".png", ".tif"])
def test_unreadable_and_truncated_images(tmp_path, content, suffix):
    p = tmp_path / f"bad{suffix}"
    if content is None:  # a real file cut short
        good = write_image(tmp_path / f"good{suffix}", np.arange(4000, dtype=np.uint16).reshape(40, 100), bit_depth=16)
        content = good.read_bytes()[:300]
    p.write_bytes(content)
    with pytest.raises(ImageReadError, match=str(p.name)):
        read_image(p)
    with pytest.raises(ImageReadError, match=str(p.name)):
        read_depth_map(p, scale=1.0, offset=0.0)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ImageReadError, match="no such file"):
        read_image(tmp_path / "nope.png")
    with pytest.raises(ImageReadError, match="directory"):
        read_image(tmp_path)
    with pytest.raises(ImageReadError, match="unsupported depth-map suffix"):
        read_depth_map(tmp_path / "x.jpg")


def _map(h=12, w=16):
    v = np.linspace(2.5, 11.0, h * w).reshape(h, w)
    v[3, 4] = np.nan
    return v


@pytest.mark.parametrize(
    ("suffix", "atol"),
    [
        (".tif", 1e-6),  # float32 storage: 2^-24 relative of v <= 11
        (".pfm", 1e-6),  # float32
        (".npy", 0.0),  # float64, exact
        (".png", (11.0 - 2.5) / 65534 / 2 + 1e-12),  # 16-bit quantisation: half a step
    ],
)
def test_depth_map_round_trip(tmp_path, suffix, atol):
    v = _map()
    p = write_depth_map(tmp_path / f"d{suffix}", v)
    d = read_depth_map(p)
    assert d.shape == v.shape
    assert d.n_nan + d.n_zero == 1 and np.isnan(d.virtual_depth[3, 4])
    ok = np.isfinite(v)
    np.testing.assert_allclose(d.virtual_depth[ok], v[ok], rtol=0, atol=atol)
    if suffix == ".png":
        assert sidecar_path(p).is_file() and d.encoding is not None and d.n_zero == 1


def test_zero_and_nan_are_counted_not_kept(tmp_path):
    v = np.full((5, 6), 4.0, np.float32)
    v[0, :] = 0.0
    v[1, :2] = np.nan
    v[2, 0] = np.inf
    p = tmp_path / "z.npy"
    np.save(p, v)
    d = read_depth_map(p)
    assert (d.n_zero, d.n_nan, d.n_valid) == (6, 3, 21)
    assert np.isnan(d.virtual_depth).sum() == 9


def test_png_depth_needs_scale(tmp_path):
    from PIL import Image

    p = tmp_path / "raw.png"
    Image.fromarray(np.full((4, 4), 1000, np.uint16)).save(p)
    with pytest.raises(ImageReadError, match="scale and offset") as exc:
        read_depth_map(p)
    assert str(p) in str(exc.value)
    d = read_depth_map(p, scale=0.004, offset=1.0)  # user values
    np.testing.assert_allclose(d.virtual_depth, 5.0, atol=1e-12)  # 1000 * 0.004 + 1
    sidecar_path(p).write_text(json.dumps({"quantity": "virtual_depth", "scale": 0.002, "offset": 0.5}))
    np.testing.assert_allclose(read_depth_map(p).virtual_depth, 2.5, atol=1e-12)  # 1000 * 0.002 + 0.5
    np.testing.assert_allclose(read_depth_map(p, scale=0.004, offset=1.0).virtual_depth, 5.0, atol=1e-12)  # caller wins


@pytest.mark.parametrize(
    ("doc", "match"),
    [
        ({"quantity": "depth_mm", "scale": 1, "offset": 0}, "virtual_depth"),
        ({"quantity": "virtual_depth", "scale": 1}, "missing key"),
        ({"quantity": "virtual_depth", "scale": -1, "offset": 0}, "scale"),
        ({"quantity": "virtual_depth", "scale": 1, "offset": 0, "units": "mm"}, "unknown key"),
    ],
)
def test_bad_sidecar(tmp_path, doc, match):
    from PIL import Image

    p = tmp_path / "m.png"
    Image.fromarray(np.full((4, 4), 10, np.uint16)).save(p)
    sidecar_path(p).write_text(json.dumps(doc))
    with pytest.raises(ImageReadError, match=match):
        read_depth_map(p)


def test_check_depth_map_against_camera(tmp_path):
    cam = default_camera().replace(sensor_size_px=(16, 12), principal_point_px=(7.5, 5.5))
    d = read_depth_map(write_depth_map(tmp_path / "d.npy", _map()))
    chk = check_depth_map(d, cam)
    assert chk.n_valid == 16 * 12 - 1 and chk.n_below_min == 0
    big = default_camera()
    with pytest.raises(DepthMapError, match=r"16 x 12 px but the camera's sensor is 1920 x 1200") as exc:
        check_depth_map(d, big)
    assert "d.npy" in str(exc.value)
    mm = read_depth_map(write_depth_map(tmp_path / "mm.npy", _map() * 100.0))  # a metric map in mm, not v
    with pytest.raises(DepthMapError, match="outside the camera's virtual-depth range"):
        check_depth_map(mm, cam)
    few = _map()
    few[0, :5] = 1.5  # 5 pixels below v_min = 2: counted, not refused
    chk = check_depth_map(read_depth_map(write_depth_map(tmp_path / "few.npy", few)), cam)
    assert chk.n_below_min == 5
    empty = np.full((12, 16), np.nan)
    with pytest.raises(DepthMapError, match="no pixel has a depth"):
        check_depth_map(read_depth_map(write_depth_map(tmp_path / "e.npy", empty)), cam)


def test_rgb_depth_map_refused(tmp_path):
    p = write_image(tmp_path / "rgb.png", np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(ImageReadError, match="single-channel"):
        read_depth_map(p, scale=1.0, offset=0.0)


def test_a_map_of_every_kth_pixel_is_recognised_with_its_step(tmp_path):
    cam = default_camera().replace(sensor_size_px=(16, 12), principal_point_px=(7.5, 5.5))
    full = _map()
    for k, shape in ((2, (6, 8)), (3, (4, 6))):  # ceil(12 / k) x ceil(16 / k)
        d = read_depth_map(write_depth_map(tmp_path / f"k{k}.npy", full[::k, ::k]))
        assert d.shape == shape and check_depth_map(d, cam).step_px == k
    assert check_depth_map(read_depth_map(write_depth_map(tmp_path / "k1.npy", full)), cam).step_px == 1
    # no k gives 7 x 5 for a 16 x 12 sensor (ceil(16/3) = 6, ceil(16/2) = 8): refused, not guessed
    with pytest.raises(DepthMapError, match=r"7 x 5 px but the camera's sensor is 16 x 12"):
        check_depth_map(read_depth_map(write_depth_map(tmp_path / "odd.npy", full[:5, :7])), cam)
    # 4 x 3 is ceil(16/k) x ceil(12/k) for k = 4 and for k = 5: the size cannot tell, so it is refused
    with pytest.raises(DepthMapError, match=r"every k-th pixel for k in \[4, 5\]"):
        check_depth_map(read_depth_map(write_depth_map(tmp_path / "k5.npy", full[::5, ::5])), cam)
