#!/usr/bin/env python3
"""Builds the importable mmst_client package: its Python sources plus gRPC stubs generated from the
project's proto by Debian's protoc and grpc_python_plugin (python3-grpc-tools bundles a protoc too
old for the proto's `optional` fields).

Usage: gen_stubs.py [--out DIR] [--proto-dir DIR] [--protoc PATH] [--plugin PATH]
Writes DIR/mmst_client/ (default DIR: build/python); use it with PYTHONPATH=DIR.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PROTO = "mmst/v1/predictor.proto"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=os.path.join(ROOT, "build", "python"))
    p.add_argument("--proto-dir", default=os.path.join(ROOT, "proto"))
    p.add_argument("--protoc", default=shutil.which("protoc") or "/usr/bin/protoc")
    p.add_argument("--plugin", default=shutil.which("grpc_python_plugin") or "/usr/bin/grpc_python_plugin")
    a = p.parse_args()
    package = os.path.join(a.out, "mmst_client")
    stubs = os.path.join(package, "_proto")
    # Sources first, so a stale stub can never sit beside new sources (or the other way round).
    if os.path.isdir(package):
        shutil.rmtree(package)
    shutil.copytree(os.path.join(HERE, "mmst_client"), package,
                    ignore=shutil.ignore_patterns("__pycache__", "_proto"))
    os.makedirs(stubs)
    cmd = [a.protoc, f"-I{a.proto_dir}", f"--python_out={stubs}", f"--grpc_python_out={stubs}",
           f"--plugin=protoc-gen-grpc_python={a.plugin}", os.path.join(a.proto_dir, PROTO)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"gen_stubs: {' '.join(cmd)} failed:\n{r.stderr}")
    # protoc writes mmst/v1/predictor_pb2{,_grpc}.py; the grpc module imports its messages as the
    # top-level package `mmst.v1`, which lives inside ours: make that import relative.
    generated = os.path.join(stubs, "mmst", "v1")
    for d in (stubs, os.path.join(stubs, "mmst"), generated):
        open(os.path.join(d, "__init__.py"), "a").close()
    grpc_module = os.path.join(generated, "predictor_pb2_grpc.py")
    with open(grpc_module) as f:
        text = f.read()
    text, n = re.subn(r"^from mmst\.v1 import predictor_pb2", "from . import predictor_pb2", text, flags=re.M)
    if n != 1:
        sys.exit(f"gen_stubs: unexpected import layout in {grpc_module}")
    with open(grpc_module, "w") as f:
        f.write(text)
    print(f"gen_stubs: wrote {package} (stubs from {os.path.join(a.proto_dir, PROTO)})")


if __name__ == "__main__":
    main()
