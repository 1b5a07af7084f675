"""Copy a trained model under a new name, with its VecNormalize statistics, e.g. into ``models/``.

    python -m train.export runs/NAME/model.zip models/NAME.zip

The copy's metadata names the renamed statistics file (``models/NAME.vecnormalize.pkl``); everything
else in the zip is copied byte for byte.
"""

from __future__ import annotations

import argparse
import json
import shutil
import zipfile
from pathlib import Path

from baselines.sb3_policy import METADATA_KEY, check_model
from train.trainer import VECNORMALIZE_SUFFIX


def export_model(source: str | Path, target: str | Path) -> Path:
    """``target`` (a .zip) and, when the model normalises observations, ``<target stem>.vecnormalize.pkl``."""
    source, target = Path(source), Path(target)
    if target.suffix != ".zip":
        raise ValueError(f"target must end in .zip, got {str(target)!r}")
    metadata = check_model(source)
    target.parent.mkdir(parents=True, exist_ok=True)
    stats = metadata.get("vecnormalize")
    new_stats = target.stem + VECNORMALIZE_SUFFIX if stats else None
    if stats:
        shutil.copyfile(source.parent / stats, target.parent / new_stats)
    tmp = target.with_name(target.name + ".partial")
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(payload)
                data[METADATA_KEY] = {**data[METADATA_KEY], "vecnormalize": new_stats}
                payload = json.dumps(data, indent=4).encode()
            zout.writestr(item, payload)
    tmp.replace(target)
    check_model(target)
    return target


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m train.export", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("source", type=Path, help="a model zip written by python -m train")
    parser.add_argument("target", type=Path, help="the copy, e.g. models/NAME.zip")
    args = parser.parse_args(argv)
    try:
        path = export_model(args.source, args.target)
    except (FileNotFoundError, ValueError) as error:
        parser.error(str(error))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
