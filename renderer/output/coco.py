"""The clip's annotations as one COCO instances file: an image per frame (with its camera and the
files of each pass), an annotation per balloon in view (box, RLE mask, visible fraction, its
3-D position; `instance_id` is the same balloon in every frame), one category."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from renderer import __version__

BALLOON = {"id": 1, "name": "balloon", "supercategory": "aircraft"}


def coco(
    records: Iterable[dict[str, Any]], files: Iterable[dict[str, str]], name: str
) -> dict[str, Any]:
    """COCO from each frame's annotations (frame/annotations.frame_record) and its files."""
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    for record, paths in zip(records, files, strict=True):
        k, camera = record["frame"], record["camera"]
        images.append(
            {
                "id": k,
                "file_name": next(iter(paths.values())),
                "width": camera["width"],
                "height": camera["height"],
                "frame": k,
                "time": record["time"],
                "camera": camera,
                "passes": paths,
            }
        )
        for balloon in record["balloons"]:
            if not balloon["area"]:
                continue
            annotations.append(
                {
                    "id": len(annotations) + 1,
                    "image_id": k,
                    "category_id": BALLOON["id"],
                    "bbox": balloon["bbox"],
                    "area": balloon["area"],
                    "segmentation": balloon["segmentation"],
                    "iscrowd": 0,
                    "balloon": balloon["index"],
                    "instance_id": balloon["instance_id"],
                    "position": balloon["position"],
                    "visible_fraction": balloon["visible_fraction"],
                }
            )
    return {
        "info": {"description": name, "version": f"cappa {__version__}"},
        "images": images,
        "annotations": annotations,
        "categories": [BALLOON],
    }
