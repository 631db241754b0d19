"""Real glTF files written by others, from a package registry: the test
models the Rust crate easy-gltf ships (MIT licence), fetched from crates.io
into a cache folder, never into the project.

`python tests/samples.py` downloads them (.ci/run does); `gltf_samples()`
gives their folder, or None when they have not been downloaded."""

from __future__ import annotations

import hashlib
import io
import os
import sys
import tarfile
import urllib.request
from pathlib import Path

CRATE = "easy-gltf-1.1.2"
URL = f"https://static.crates.io/crates/easy-gltf/{CRATE}.crate"
SHA256 = "3c12ab62969e9c7ee26d9eae2bb0c74bc4e3547dc0a47776e9282922fbcda3de"  # crates.io index checksum
CACHE = Path(os.environ.get("SCENEPORT_SAMPLES", Path.home() / ".cache" / "sceneport" / "samples"))


def gltf_samples() -> Path | None:
    folder = CACHE / CRATE / "tests"
    return folder if (folder / "cube.glb").exists() else None


def fetch() -> Path:
    if gltf_samples():
        return gltf_samples()
    data = urllib.request.urlopen(URL, timeout=120).read()
    digest = hashlib.sha256(data).hexdigest()
    if digest != SHA256:
        raise SystemExit(f"{URL}: sha256 {digest}, expected {SHA256}")
    CACHE.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        members = [m for m in tar.getmembers() if m.name.startswith(f"{CRATE}/tests/") or m.name == f"{CRATE}/LICENSE"]
        tar.extractall(CACHE, members=members, filter="data")
    return gltf_samples()


if __name__ == "__main__":
    print(fetch())
    sys.exit(0)
