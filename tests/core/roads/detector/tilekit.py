"""Small labelled tiles written for real in each layout ``delineate train`` reads."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def tile(seed: int, size: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """An RGB uint8 tile (green noise with a grey road 5 px wide) and its 0/255 mask."""
    rng = np.random.default_rng(seed)
    img = np.empty((size, size, 3), np.uint8)
    img[:] = (70, 110, 60)
    img = np.clip(img + rng.normal(0, 12, img.shape), 0, 255).astype(np.uint8)
    mask = np.zeros((size, size), np.uint8)
    a = int(rng.integers(8, size - 8))
    if seed % 2:
        cv2.line(mask, (a, 0), (size - a, size - 1), 255, 5)
    else:
        cv2.line(mask, (0, a), (size - 1, size - a), 255, 5)
    img[mask > 0] = (150, 150, 150)
    return img, mask


def write_png(path: Path, rgb: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arr = rgb[:, :, ::-1] if rgb.ndim == 3 else rgb
    assert cv2.imwrite(str(path), arr)


def images_masks(root: Path, n: int = 4, size: int = 64) -> Path:
    """``root/images/tile_i.png`` + ``root/masks/tile_i.png``."""
    for i in range(n):
        img, mask = tile(i, size)
        write_png(root / "images" / f"tile_{i}.png", img)
        write_png(root / "masks" / f"tile_{i}.png", mask)
    return root


def deepglobe(root: Path, n: int = 3, size: int = 64) -> Path:
    """``root/<id>_sat.jpg`` + ``root/<id>_mask.png``."""
    for i in range(n):
        img, mask = tile(10 + i, size)
        root.mkdir(parents=True, exist_ok=True)
        assert cv2.imwrite(str(root / f"{100 + i}_sat.jpg"), img[:, :, ::-1])
        write_png(root / f"{100 + i}_mask.png", mask)
    return root


def massachusetts(root: Path, n: int = 3, size: int = 64, resolution_m: float = 1.0) -> Path:
    """``root/tiff/train/<id>.tiff`` (GeoTIFF, UTM 19N) + ``root/tiff/train_labels/<id>.tif``."""
    import rasterio
    from rasterio.transform import from_origin

    for i in range(n):
        img, mask = tile(20 + i, size)
        name = f"{10078660 + 15 * i * 10000}_15"
        transform = from_origin(300_000 + 2000 * i, 4_700_000, resolution_m, resolution_m)
        for folder, data, ext in (("train", img, "tiff"), ("train_labels", mask, "tif")):
            path = root / "tiff" / folder / f"{name}.{ext}"
            path.parent.mkdir(parents=True, exist_ok=True)
            bands = np.moveaxis(data, -1, 0) if data.ndim == 3 else data[None]
            with rasterio.open(path, "w", driver="GTiff", width=size, height=size,
                               count=bands.shape[0], dtype="uint8", crs="EPSG:32619",
                               transform=transform) as ds:
                ds.write(bands)
    return root
