"""Copy a trained model under a new name, with its VecNormalize statistics, e.g. into ``models/``; or convert
a model in place to files that load without unpickling.

    python -m train.export runs/NAME/model.zip models/NAME.zip
    python -m train.export --convert runs/NAME/model.zip --trust-pickle
    python -m train.export --convert logs/ppo/UAVSuddenThreat-v0_1/UAVSuddenThreat-v0/vecnormalize.pkl --trust-pickle

A copy's metadata names the renamed statistics (``models/NAME.vecnormalize.npz``; the ``.pkl`` twin is
copied too when there is one); everything else in the zip is copied byte for byte.

``--convert`` (for a model of this project written before 0.5, and only for files you trust: it unpickles
the statistics ``.pkl``) writes the ``.npz`` statistics next to the ``.pkl``, and rewrites the zip's ``data``
without the pickled training state (``STRIPPED``: SB3 rebuilds it on load) and with the metadata naming the
``.npz``; ``policy.pth`` and every other entry are copied byte for byte. ``PPO.load`` etc. still read it.
Given a statistics ``.pkl`` (e.g. rl-zoo3's ``vecnormalize.pkl``), it writes the ``.npz`` twin only.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import zipfile
from pathlib import Path

from baselines.agents.sb3_policy import (
    METADATA_KEY,
    PICKLE_SUFFIX,
    STATISTICS_SUFFIX,
    TRUST_FLAG,
    check_model,
    load_vecnormalize,
    pickled_entries,
    save_statistics,
    statistics_file,
    statistics_files,
)
from train.trainer import VECNORMALIZE_SUFFIX

#: The pickled ``data`` entries ``--convert`` keeps: SB3's own ``load`` needs them (this project's loader
#: reads their plain JSON fields only).
KEPT = ("policy_class", "policy_kwargs", "observation_space", "action_space")


def _rewrite(source: Path, target: Path, change) -> None:
    """``target`` as a copy of zip ``source`` whose ``data`` JSON is ``change(data)``, written atomically."""
    tmp = target.with_name(target.name + ".partial")
    try:
        with zipfile.ZipFile(source) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                payload = zin.read(item.filename)
                if item.filename == "data":
                    payload = json.dumps(change(json.loads(payload)), indent=4).encode()
                zout.writestr(item, payload)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, target)


def export_model(source: str | Path, target: str | Path) -> Path:
    """``target`` (a .zip) and, when the model normalises observations, ``<target stem>.vecnormalize.npz``
    (and the ``.pkl`` twin when the source has one)."""
    source, target = Path(source), Path(target)
    if target.suffix != ".zip":
        raise ValueError(f"target must end in .zip, got {str(target)!r}")
    metadata = check_model(source)
    target.parent.mkdir(parents=True, exist_ok=True)
    stats = metadata.get("vecnormalize")
    new_stats = None
    if stats:
        stem = target.stem + VECNORMALIZE_SUFFIX.removesuffix(PICKLE_SUFFIX)
        for path in statistics_files(source.parent / stats):
            shutil.copyfile(path, target.parent / (stem + path.suffix))
        new_stats = stem + statistics_file(source.parent / stats).suffix
    _rewrite(source, target, lambda data: {**data, METADATA_KEY: {**data[METADATA_KEY], "vecnormalize": new_stats}})
    check_model(target)
    return target


def convert_statistics(path: str | Path, trust_pickle: bool = False) -> Path:
    """The ``.npz`` twin of the VecNormalize pickle ``path``, written atomically; returns it."""
    path = Path(path)
    npz = path.with_suffix(STATISTICS_SUFFIX)
    normalizer = load_vecnormalize(path, trust_pickle)
    tmp = npz.with_name(npz.name + ".partial")
    save_statistics(normalizer, tmp)
    os.replace(tmp, npz)
    return npz


def convert_model(path: str | Path, trust_pickle: bool = False) -> Path:
    """Convert model zip ``path`` in place (see the module docstring), or write the ``.npz`` of a statistics
    ``.pkl``; returns what was written. UntrustedFileError when the statistics are a pickle and
    ``trust_pickle`` is not given."""
    path = Path(path)
    if path.suffix == PICKLE_SUFFIX:
        if not path.is_file():
            raise FileNotFoundError(f"statistics {str(path)!r} do not exist")
        return convert_statistics(path, trust_pickle)
    metadata = check_model(path)
    stats = metadata.get("vecnormalize")
    new_stats = stats
    if stats:
        named = path.parent / stats
        npz = named.with_suffix(STATISTICS_SUFFIX)
        if statistics_file(named) != npz:
            convert_statistics(named, trust_pickle)
        new_stats = os.path.relpath(npz, path.parent)

    def change(data: dict) -> dict:
        kept = {key: value for key, value in data.items() if key in KEPT or key not in pickled_entries(data)}
        return {**kept, METADATA_KEY: {**data[METADATA_KEY], "vecnormalize": new_stats}}

    _rewrite(path, path, change)
    check_model(path)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m train.export", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("source", type=Path, help="a model zip written by python -m train")
    parser.add_argument("target", type=Path, nargs="?", help="the copy, e.g. models/NAME.zip")
    parser.add_argument("--convert", action="store_true", help="convert SOURCE (a model zip, or a statistics "
                        ".pkl) in place (no TARGET)")
    parser.add_argument(TRUST_FLAG, dest="trust_pickle", action="store_true",
                        help="with --convert: unpickle SOURCE's statistics .pkl (only for a file you trust)")
    args = parser.parse_args(argv)
    if args.convert == (args.target is not None):
        parser.error("give SOURCE TARGET to copy, or --convert SOURCE to convert in place")
    try:
        path = convert_model(args.source, args.trust_pickle) if args.convert else \
            export_model(args.source, args.target)
    except (FileNotFoundError, ValueError) as error:
        parser.error(str(error))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
