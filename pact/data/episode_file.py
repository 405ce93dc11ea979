"""One demonstration episode on disk: a deterministic zip archive with random access per frame.

Why a zip archive (and not HDF5 or zarr):
- Random access: every frame is its own member (``image/000123.png``), found through the zip's
  central directory, so a loader decodes exactly the frame it needs without reading the others.
- Compressed: images are PNG (lossless, the default) or JPEG encoded with OpenCV and stored as is;
  the low-dimensional arrays are ``.npy`` members compressed with deflate.
- Integrity for free: zip keeps a CRC-32 of every member and Python checks it on every read, so a
  flipped byte inside an image or array is caught at the frame that holds it; a truncated file
  loses its central directory and fails to open. The manifest's sha256 covers the whole file.
- Same seed, same bytes: the writer fixes everything a zip records besides the data (member
  order, a 1980-01-01 timestamp, file attributes, compression level), so an episode re-collected
  from the same seed is byte-identical; HDF5 would need care to keep timestamps and allocation
  order out of the file, and zarr writes a directory of many small files per episode.
- Only the standard library, NumPy and OpenCV are needed to read it, and ``unzip -l`` shows it.

Layout of ``<stiffness>_<direction>_<trial>.zip``::

    arrays/<key>.npy       every non-image record array, (T, ...) as in docs/architecture.md
    image/000000.png ...   one encoded frame per 30 Hz step, (H, W, 3) RGB uint8
    meta.json              trial metadata + collection bookkeeping (attempts, failures, ...)

Images are stored already resized to ``data.store_image_size`` (square, like the paper's
640x480 -> 224x224 resize) to keep files small; the loader resizes again to the model's input
size only if the two differ. Set ``store_image_size`` to the model's ``image_size`` for the
exact pixels the policy sees at inference.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pact.common.errors import PactError
from pact.data.transforms import resize_image

# The episode record contract (docs/architecture.md): key -> (trailing shape, dtype).
RECORD_SPEC: dict[str, tuple[tuple[int, ...], np.dtype]] = {
    "external_torque": ((7,), np.dtype(np.float32)),
    "joint_position": ((7,), np.dtype(np.float32)),
    "joint_velocity": ((7,), np.dtype(np.float32)),
    "joint_target": ((7,), np.dtype(np.float32)),
    "stiffness": ((7,), np.dtype(np.float32)),
    "damping": ((7,), np.dtype(np.float32)),
    "box_pose": ((7,), np.dtype(np.float32)),
    "human_force": ((3,), np.dtype(np.float32)),
    "phase": ((), np.dtype(np.int8)),
}
META_KEYS = (
    "direction",
    "stiffness_profile",
    "seed",
    "human_model",
    "success",
    "failure_reason",
    "length",
)
IMAGE_CODECS = {"png": ".png", "jpeg": ".jpg"}

# Fixed zip metadata, so that identical content gives identical bytes.
_ZIP_DATE_TIME = (1980, 1, 1, 0, 0, 0)
_ZIP_FILE_MODE = 0o644 << 16
_DEFLATE_LEVEL = 6
_META_MEMBER = "meta.json"


class DatasetError(PactError, ValueError):
    """A store file (episode, manifest, stats) is missing, truncated, tampered or malformed.

    A PactError, so ``python -m pact.<verb>`` prints it without a traceback and exits 1.
    """


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write a temporary sibling, flush it to disk, rename: readers see old or new, never half."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def to_jsonable(value: Any) -> Any:
    """NumPy scalars/arrays and tuples -> plain JSON types (meta extras come from the simulator)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def validate_record(record: dict[str, np.ndarray], where: str) -> dict[str, np.ndarray]:
    """Check a trial record against the contract; returns it with float/int dtypes normalised.

    ``where`` names the trial in error messages (condition, seed).
    """
    missing = [k for k in ("image", *RECORD_SPEC) if k not in record]
    if missing:
        raise ValueError(f"{where}: trial record lacks keys {missing}")
    image = np.asarray(record["image"])
    if image.ndim != 4 or image.shape[3] != 3 or image.dtype != np.uint8:
        raise ValueError(
            f"{where}: 'image' must be (T, H, W, 3) uint8, got {image.shape} {image.dtype}"
        )
    length = image.shape[0]
    clean: dict[str, np.ndarray] = {"image": image}
    for key, value in record.items():
        if key == "image":
            continue
        array = np.asarray(value)
        if key in RECORD_SPEC:
            trailing, dtype = RECORD_SPEC[key]
            if array.shape != (length, *trailing):
                raise ValueError(
                    f"{where}: {key!r} must have shape {(length, *trailing)}, got {array.shape}"
                )
            if dtype.kind == "f" and not np.all(np.isfinite(array)):
                raise ValueError(f"{where}: {key!r} contains NaN or Inf")
            array = array.astype(dtype, copy=False)
        elif array.ndim == 0 or array.shape[0] != length:
            raise ValueError(f"{where}: extra record array {key!r} must have {length} rows")
        clean[key] = np.ascontiguousarray(array)
    return clean


def encode_image(image: np.ndarray, codec: str, jpeg_quality: int, png_compression: int) -> bytes:
    """(H, W, 3) RGB uint8 -> encoded bytes (OpenCV works in BGR, hence the channel flip)."""
    bgr = np.ascontiguousarray(image[:, :, ::-1])
    if codec == "png":
        ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, int(png_compression)])
    elif codec == "jpeg":
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    else:
        raise ValueError(f"data.image_codec must be one of {sorted(IMAGE_CODECS)}, got {codec!r}")
    if not ok:
        raise RuntimeError(f"OpenCV failed to encode a {image.shape} image as {codec}")
    return buf.tobytes()


def decode_image(data: bytes) -> np.ndarray | None:
    """Encoded bytes -> (H, W, 3) RGB uint8, or None when the bytes are not a valid image."""
    bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        return None
    return np.ascontiguousarray(bgr[:, :, ::-1])


def _npy_bytes(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def _zip_member(name: str, compress: bool) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=_ZIP_DATE_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    info.external_attr = _ZIP_FILE_MODE
    info.create_system = 3  # unix, whatever machine writes it
    return info


def encode_episode(
    record: dict[str, np.ndarray],
    meta: dict[str, Any],
    *,
    store_image_size: int | None,
    image_codec: str = "png",
    jpeg_quality: int = 95,
    png_compression: int = 3,
) -> bytes:
    """A validated record + metadata -> the episode file's bytes (deterministic).

    record: the trial arrays, ``image`` (T, H, W, 3) uint8 at camera resolution, the rest (T, ...).
    The images are resized to (store_image_size, store_image_size) unless it is None.
    """
    images = record["image"]
    if store_image_size is not None:
        images = [resize_image(frame, int(store_image_size)) for frame in images]
    height, width = images[0].shape[:2] if len(images) else (0, 0)
    extension = IMAGE_CODECS.get(image_codec)
    if extension is None:
        raise ValueError(
            f"data.image_codec must be one of {sorted(IMAGE_CODECS)}, got {image_codec!r}"
        )
    full_meta = dict(meta)
    full_meta["image"] = {
        "codec": image_codec,
        "height": int(height),
        "width": int(width),
        "frames": len(images),
    }
    full_meta["arrays"] = sorted(k for k in record if k != "image")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for key in sorted(k for k in record if k != "image"):
            info = _zip_member(f"arrays/{key}.npy", compress=True)
            archive.writestr(info, _npy_bytes(record[key]), compresslevel=_DEFLATE_LEVEL)
        for t, frame in enumerate(images):
            encoded = encode_image(frame, image_codec, jpeg_quality, png_compression)
            archive.writestr(_zip_member(f"image/{t:06d}{extension}", compress=False), encoded)
        meta_text = json.dumps(to_jsonable(full_meta), sort_keys=True, indent=1)
        archive.writestr(_zip_member(_META_MEMBER, compress=True), meta_text.encode())
    return buffer.getvalue()


class EpisodeReader:
    """Random access to one episode file: metadata and arrays at open, frames on demand.

    Every failure raises DatasetError naming the file (and ``context``, e.g. its manifest entry).
    """

    def __init__(self, path: Path, context: str = ""):
        self.path = Path(path)
        self._context = f" ({context})" if context else ""
        if not self.path.is_file():
            raise self._error("episode file is missing")
        try:
            self._zip = zipfile.ZipFile(self.path, "r")
        except (zipfile.BadZipFile, OSError) as err:
            raise self._error(
                f"not a readable episode archive, truncated or corrupted ({err})"
            ) from None
        try:
            self.meta = json.loads(self._read_member(_META_MEMBER))
        except json.JSONDecodeError as err:
            raise self._error(f"meta.json is not valid JSON ({err})") from None
        missing = [k for k in (*META_KEYS, "image") if k not in self.meta]
        if missing:
            raise self._error(f"meta.json lacks keys {missing}")
        image_meta = self.meta["image"]
        self.length = int(self.meta["length"])
        self._extension = IMAGE_CODECS.get(image_meta.get("codec"), "")
        if not self._extension:
            raise self._error(f"unknown image codec {image_meta.get('codec')!r} in meta.json")
        if int(image_meta.get("frames", -1)) != self.length:
            raise self._error(
                f"meta.json says {self.length} steps but {image_meta.get('frames')} frames"
            )

    def _error(self, what: str) -> DatasetError:
        return DatasetError(f"{self.path}: {what}{self._context}")

    def _read_member(self, name: str) -> bytes:
        try:
            return self._zip.read(name)
        except KeyError:
            raise self._error(f"member {name!r} is missing") from None
        except (zipfile.BadZipFile, OSError, EOFError, ValueError) as err:
            # BadZipFile covers CRC mismatches: the bytes of this member were changed on disk.
            raise self._error(f"member {name!r} is corrupted ({err})") from None
        except Exception as err:  # zlib.error on a damaged deflate stream
            raise self._error(f"member {name!r} cannot be decompressed ({err})") from None

    def array(self, key: str) -> np.ndarray:
        """One record array, (T, ...)."""
        data = self._read_member(f"arrays/{key}.npy")
        try:
            array = np.lib.format.read_array(io.BytesIO(data), allow_pickle=False)
        except Exception as err:
            raise self._error(f"arrays/{key}.npy is not a valid .npy array ({err})") from None
        if array.ndim == 0 or array.shape[0] != self.length:
            raise self._error(f"{key!r} has shape {array.shape}, expected {self.length} rows")
        expected = RECORD_SPEC.get(key)
        if expected is not None and (array.shape[1:] != expected[0] or array.dtype != expected[1]):
            raise self._error(
                f"{key!r} is {array.shape} {array.dtype}, "
                f"expected (T, *{expected[0]}) {expected[1]}"
            )
        return array

    def arrays(self) -> dict[str, np.ndarray]:
        return {key: self.array(key) for key in self.meta.get("arrays", RECORD_SPEC)}

    def frame(self, t: int) -> np.ndarray:
        """Frame t, (H, W, 3) RGB uint8 at the stored size."""
        if not 0 <= t < self.length:
            raise IndexError(f"{self.path}: frame {t} outside 0..{self.length - 1}")
        image = decode_image(self._read_member(f"image/{t:06d}{self._extension}"))
        if image is None:
            raise self._error(f"frame {t} does not decode as an image")
        return image

    def frames(self) -> np.ndarray:
        """All frames, (T, H, W, 3) uint8."""
        return np.stack([self.frame(t) for t in range(self.length)])

    def close(self) -> None:
        self._zip.close()

    def __enter__(self) -> EpisodeReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def load_episode(path: Path, context: str = "") -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The whole episode: (record with ``image`` (T, H, W, 3) uint8 and every array, meta)."""
    with EpisodeReader(path, context) as reader:
        record = reader.arrays()
        record["image"] = reader.frames()
        return record, dict(reader.meta)
