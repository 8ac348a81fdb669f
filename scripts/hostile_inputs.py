#!/usr/bin/env python3
"""Hostile-input sweep of the fieldsense executable (standard library only).

    scripts/hostile_inputs.py FIELDSENSE_EXE [--jobs 2] [--out DIR] [--family NAME ...]

Runs several hundred bad inputs in six families — configs and --set,
meshes, robot fk/ik, import-vtk/simulate, output directories/resume/report,
HDF5 files — against the executable and classifies each outcome:

  error     exit 1 or 2 with a message that names the input (key, flag or file)
  flawed    exit 1 or 2, but the message does not name the input
  accepted  exit 0 where the input is out of range or malformed (silently wrong)
  ok        exit 0 where the input is valid (boundary values that must work)
  crash     killed by a signal or exit >= 128 (abort, segfault, uncaught exception)
  hang      no exit within the case's time limit

Writes DIR/cases.csv (every case) and DIR/summary.md (the table per family)
and exits 1 if any case is flawed, accepted, a crash or a hang. The small
scenario's ground truth is simulated once into DIR/cache (about a minute).
"""
import argparse
import concurrent.futures
import csv
import math
import os
import random
import shutil
import signal
import struct
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SMALL = os.path.join(ROOT, "configs", "small.yaml")


class Case:
    def __init__(self, family, name, args, expect="error", names=None, timeout=120, stdin=None, setup=None, cwd=None, same=None):
        self.family, self.name, self.args, self.expect = family, name, args, expect
        self.same = same  # for "either": exit 0 is fine only if same() (the outputs equal the undamaged input's)
        self.names = names or []  # strings the error message must contain (any one)
        self.timeout, self.setup, self.cwd = timeout, setup, cwd


def run_case(exe, c):
    if c.setup:
        c.setup()
    try:
        p = subprocess.run([exe] + c.args, capture_output=True, text=True, timeout=c.timeout, cwd=c.cwd,
                           errors="replace")
    except subprocess.TimeoutExpired:
        return "hang", None, ""
    msg = (p.stderr.strip() or p.stdout.strip()).splitlines()
    last = " | ".join(m for m in msg if "error" in m.lower() or "fieldsense:" in m)[-400:] or (msg[-1] if msg else "")
    code = p.returncode
    if code < 0 or code >= 128:
        return "crash", code, last
    if code == 0:
        return ("ok" if c.expect == "ok" else "accepted"), code, last
    if c.expect == "ok":
        return "flawed", code, "valid input refused: " + last
    text = p.stderr + p.stdout
    if c.names and not any(n in text for n in c.names):
        return "flawed", code, last
    return "error", code, last


# --- families ---------------------------------------------------------------

def flatten(prefix, node, out):
    if isinstance(node, dict):
        for k, v in node.items():
            flatten(prefix + [k], v, out)
    else:
        out.append((".".join(prefix), node))


def parse_default_keys(exe):
    """The numeric keys of the embedded default config (configs/default.yaml),
    read with a minimal YAML subset parser (mappings, scalars, flow lists)."""
    keys = []
    stack = []  # (indent, key)
    with open(os.path.join(ROOT, "configs", "default.yaml")) as f:
        for raw in f:
            line = raw.split(" #")[0].rstrip()
            if not line.strip() or line.lstrip().startswith("#") or line.lstrip().startswith("- "):
                continue
            indent = len(line) - len(line.lstrip())
            key, _, value = line.strip().partition(":")
            while stack and stack[-1][0] >= indent:
                stack.pop()
            value = value.strip()
            if value == "":
                stack.append((indent, key))
                continue
            full = ".".join([k for _, k in stack] + [key])
            try:
                float(value)
                keys.append((full, value))
            except ValueError:
                keys.append((full, value if value else ""))
    return keys


def config_cases(tmp, cache):
    cases = []
    base = ["run", SMALL, "--set", "ground_truth.cache_dir=" + cache, "-q", "--until", "0.3"]
    out = lambda n: ["-o", os.path.join(tmp, "cfg", n)]
    keys = parse_default_keys(None)
    numeric = [(k, v) for k, v in keys if _is_number(v)]
    text = [(k, v) for k, v in keys if not _is_number(v) and not v.startswith("[")]
    i = 0
    for key, _ in numeric:
        leaf = key.split(".")[-1]
        for bad in ["nan", ".inf", "-.inf", "abc", "[1, 2]", "{a: 1}", "1e999", "0x"]:
            i += 1
            cases.append(Case("configs and --set", f"--set {key}={bad}", base + ["--set", f"{key}={bad}"] + out(str(i)),
                              names=[key, leaf]))
    for key, _ in text:
        leaf = key.split(".")[-1]
        for bad in ["[1, 2]", "{a: 1}"]:
            i += 1
            cases.append(Case("configs and --set", f"--set {key}={bad}", base + ["--set", f"{key}={bad}"] + out(str(i)),
                              names=[key, leaf]))
    # Whole files.
    files = {
        "only a number": "42\n", "a list": "- 1\n- 2\n", "a string": "hello\n", "empty": "", "comments only": "# x\n# y\n",
        "broken flow": "part: [\n", "tab indentation": "part:\n\touter_length: 0.03\n", "duplicate key": "name: a\nname: b\n",
        "duplicate section": "part:\n  layers: 3\npart:\n  layers: 4\n", "unknown top key": "partt:\n  layers: 3\n",
        "unknown nested key": "part:\n  layerz: 3\n", "section as scalar": "part: 3\n", "scalar as section": "name:\n  a: 1\n",
        "binary garbage": bytes(random.Random(1).randrange(256) for _ in range(300)), "NUL bytes": "name: a\x00b\n",
        "anchor loop": "a: &x [*x]\n", "deep nesting": "a: " + "[" * 2000 + "]" * 2000 + "\n",
        "very long scalar": "name: " + "x" * 100000 + "\n", "BOM then valid": "\ufeffname: bom\n",
        "name with slash": "name: ../../escape\n", "name empty": "name: ''\n", "layers negative": "part:\n  layers: -3\n",
        "layers huge": "part:\n  layers: 100000000\n", "spacing tiny": "part:\n  control_point_spacing: 1e-9\n",
        "voxel tiny": "process:\n  voxel: 1e-7\n", "policy unknown": "run:\n  policy: best\n",
        "filter unknown": "filter:\n  kind: magic\n", "end before start": "run:\n  end_time: -5\n",
        "mesh missing": "part:\n  kind: mesh\n  mesh: /no/such.obj\n", "mesh is a directory": "part:\n  kind: mesh\n  mesh: /tmp\n",
        "truth file missing": "ground_truth:\n  file: /no/such.h5\n", "truth file not hdf5": "ground_truth:\n  file: " + SMALL + "\n",
    }
    # The files are whole configs: the small scenario's keys come as --set
    # (except those a file sets), so that none needs the default's hour-long truth.
    small_sets = ["part.outer_length=0.030", "part.outer_width=0.020", "part.beads_per_layer=1", "part.layers=6",
                  "part.substrate_length=0.050", "part.substrate_width=0.040", "part.substrate_thickness=0.006",
                  "model.active_layers=2", "planning.targets=8", "planning.sphere_views=8"]
    key_of = {"layers negative": "part.layers", "layers huge": "part.layers", "voxel tiny": "process.voxel",
              "spacing tiny": "part.control_point_spacing", "policy unknown": "run.policy", "filter unknown": "filter.kind",
              "end before start": "run.end_time", "truth file missing": "ground_truth.file", "truth file not hdf5": "ground_truth.file",
              "mesh missing": "part.mesh", "mesh is a directory": "part.mesh", "name with slash": "name", "name empty": "name",
              "very long scalar": "name", "unknown top key": "partt", "unknown nested key": "layerz"}
    for name, content in files.items():
        path = os.path.join(tmp, "cfgfiles", name.replace(" ", "_") + ".yaml")
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "wb") as f:
            f.write(content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass"))
        i += 1
        expect = "error"
        if name == "BOM then valid":
            expect = "ok"
        sets = []
        if isinstance(content, str) and ("part:" not in content or name in ("layers negative", "layers huge", "spacing tiny")):
            for kv in small_sets:
                if key_of.get(name) != kv.split("=")[0]:
                    sets += ["--set", kv]
        names = [path, os.path.basename(path)] + ([key_of[name], key_of[name].split(".")[-1]] if name in key_of else [])
        if name == "truth file missing":
            names.append("/no/such.h5")
        if name == "mesh is a directory":
            names.append("/tmp")
        cases.append(Case("configs and --set", "config file: " + name,
                          ["run", path, "--set", "ground_truth.cache_dir=" + cache] + sets + ["-q", "--until", "0.3"] + out(str(i)),
                          expect=expect, names=names))
    i += 1
    cases.append(Case("configs and --set", "config is a directory", ["run", tmp, "-q"] + out(str(i)), names=[tmp]))
    i += 1
    cases.append(Case("configs and --set", "config missing", ["run", "/no/such.yaml", "-q"] + out(str(i)), names=["/no/such.yaml"]))
    for bad in ["noequals", "=3", "part.layers=", "part..layers=3", "part.layers=3=4", "run.policy=fixed\nname=x"]:
        i += 1
        cases.append(Case("configs and --set", f"--set '{bad}'", base + ["--set", bad] + out(str(i)), names=["--set", bad.split("=")[0] or "="]))
    return cases


def _is_number(v):
    try:
        float(v)
        return True
    except ValueError:
        return False


def write_obj(path, text):
    with open(path, "w") as f:
        f.write(text)


def mesh_cases(tmp):
    cases = []
    d = os.path.join(tmp, "mesh")
    os.makedirs(d, exist_ok=True)
    cube_v = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    cube_f = [(0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7), (0, 1, 5), (0, 5, 4), (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6),
              (3, 0, 4), (3, 4, 7)]
    obj = "".join("v %g %g %g\n" % v for v in cube_v) + "".join("f %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in cube_f)
    variants = {
        "obj": {
            "empty": "", "no faces": "v 0 0 0\nv 1 0 0\n", "index out of range": obj + "f 1 2 99\n", "index zero": obj + "f 0 1 2\n",
            "negative index beyond": obj + "f -100 1 2\n", "nan vertex": obj.replace("v 1 1 1", "v nan 1 1"),
            "inf vertex": obj.replace("v 1 1 1", "v inf 1 1"), "huge vertex": obj.replace("v 1 1 1", "v 1e308 1e308 1e308"),
            "text garbage": "hello world\n" * 10, "truncated": obj[: len(obj) // 2], "only degenerate": "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n",
            "binary garbage": None,
        },
        "ply": {
            "empty": "", "no header end": "ply\nformat ascii 1.0\nelement vertex 3\n",
            "huge vertex count": "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
            "huge face count": "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2000000000\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            "bad format": "ply\nformat ebcdic 1.0\nend_header\n", "missing z": "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0\n1 0\n0 1\n3 0 1 2\n",
            "face index out of range": "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            "list count 255": "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n255 0 1 2\n",
            "truncated binary": "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\x00\x00",
            "unknown type": "ply\nformat ascii 1.0\nelement vertex 3\nproperty quad x\nend_header\n",
            "binary garbage": None,
        },
        "stl": {
            "empty": "", "ascii no facets": "solid x\nendsolid x\n",
            "ascii nan": "solid x\nfacet normal 0 0 0\nouter loop\nvertex nan 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n",
            "ascii truncated": "solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\n",
            "binary count too large": "B" * 80 + "\xff\xff\xff\x7f", "binary short header": "abc",
            "binary garbage": None,
        },
        "off": {
            "empty": "", "header only": "OFF\n", "counts negative": "OFF\n-3 -1 0\n", "counts huge": "OFF\n2000000000 2000000000 0\n",
            "index out of range": "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n", "nan": "OFF\n3 1 0\nnan 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            "face of 1e9 vertices": "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000000 0 1 2\n", "truncated": "OFF\n3 1 0\n0 0 0\n",
            "binary garbage": None,
        },
    }
    rng = random.Random(7)
    for ext, vs in variants.items():
        for name, text in vs.items():
            path = os.path.join(d, f"{name.replace(' ', '_')}.{ext}")
            with open(path, "wb") as f:
                if text is None:
                    f.write(bytes(rng.randrange(256) for _ in range(2000)))
                else:
                    f.write(text.encode("latin-1"))
            for cmd in (["inspect", "controlpoints", path], ["inspect", "refine", path, "-o", os.path.join(d, "out.obj")]):
                # A truncated text mesh may still be a (shorter, open) mesh: refused or read, never a crash.
                expect = "either" if (name == "truncated" and ext == "obj") else "error"
                cases.append(Case("meshes", f"{ext}: {name} ({cmd[1]})", cmd, expect=expect, names=[path, os.path.basename(path)]))
    write_obj(os.path.join(d, "cube.obj"), obj)
    cube = os.path.join(d, "cube.obj")
    for name, args in {
        "unknown extension": ["inspect", "controlpoints", os.path.join(d, "cube.xyz")],
        "missing file": ["inspect", "controlpoints", os.path.join(d, "none.obj")],
        "directory": ["inspect", "controlpoints", d],
        "spacing 0": ["inspect", "controlpoints", cube, "--spacing", "0"],
        "spacing nan": ["inspect", "controlpoints", cube, "--spacing", "nan"],
        "spacing -1": ["inspect", "controlpoints", cube, "--spacing", "-1"],
        "interior spacing 1e-6": ["inspect", "controlpoints", cube, "--interior", "--interior-spacing", "1e-6"],
        "merge fraction nan": ["inspect", "controlpoints", cube, "--merge-fraction", "nan"],
        "merge fraction 5": ["inspect", "controlpoints", cube, "--merge-fraction", "5"],
        "refine levels 50": ["inspect", "refine", cube, "--levels", "50", "-o", os.path.join(d, "r.obj")],
        "refine levels -1": ["inspect", "refine", cube, "--levels", "-1", "-o", os.path.join(d, "r.obj")],
        "refine to a directory": ["inspect", "refine", cube, "-o", d],
    }.items():
        names = [n for n in [args[2] if len(args) > 2 else "", "--spacing", "--interior-spacing", "interior_spacing", "--merge-fraction", "--levels", "-o", d] if n]
        cases.append(Case("meshes", name, args, names=names))
    open(os.path.join(d, "cube.xyz"), "w").write(obj)
    cases.append(Case("meshes", "valid cube", ["inspect", "controlpoints", cube], expect="ok"))
    return cases


def robot_cases():
    cases = []
    good_q = ["0", "-1.57", "1.57", "0", "1.57", "0"]
    for i in range(6):
        for bad in ["nan", "inf", "-inf", "1e308", "abc", ""]:
            q = list(good_q)
            q[i] = bad
            cases.append(Case("robot fk/ik", f"fk q{i + 1}={bad or 'empty'}", ["robot", "fk", "--q", ",".join(q)], names=["--q", "q" + str(i + 1)]))
    cases.append(Case("robot fk/ik", "fk 5 angles", ["robot", "fk", "--q", ",".join(good_q[:5])], names=["--q"]))
    cases.append(Case("robot fk/ik", "fk 7 angles", ["robot", "fk", "--q", ",".join(good_q + ["0"])], names=["--q"]))
    cases.append(Case("robot fk/ik", "fk unknown model", ["robot", "fk", "--model", "ur3", "--q", ",".join(good_q)], names=["--model"]))
    cases.append(Case("robot fk/ik", "fk angle 7 rad (beyond ±2π)", ["robot", "fk", "--q", ",".join(["7"] + good_q[1:])], names=["--q"]))
    good_pose = ["0.4", "0.1", "0.3", "3.14", "0", "0"]
    for i in range(6):
        for bad in ["nan", "inf", "1e308", "abc"]:
            p = list(good_pose)
            p[i] = bad
            cases.append(Case("robot fk/ik", f"ik pose[{i}]={bad}", ["robot", "ik", "--pose", ",".join(p)], names=["--pose"]))
    for bad in ["nan", "inf"]:
        cases.append(Case("robot fk/ik", f"ik near={bad}", ["robot", "ik", "--pose", ",".join(good_pose), "--near", ",".join([bad] * 6)],
                          names=["--near"]))
    cases.append(Case("robot fk/ik", "ik unreachable (10 m away)", ["robot", "ik", "--pose", "10,0,0,0,0,0"],
                      names=["no ur5 joint solution"]))
    cases.append(Case("robot fk/ik", "fk valid", ["robot", "fk", "--q", ",".join(good_q)], expect="ok"))
    cases.append(Case("robot fk/ik", "ik valid", ["robot", "ik", "--pose", ",".join(good_pose)], expect="ok"))
    return cases


VTU = """<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
<UnstructuredGrid><Piece NumberOfPoints="{n}" NumberOfCells="0">
<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">{pts}</DataArray></Points>
<Cells><DataArray type="Int64" Name="connectivity" format="ascii"></DataArray><DataArray type="Int64" Name="offsets" format="ascii"></DataArray><DataArray type="UInt8" Name="types" format="ascii"></DataArray></Cells>
<PointData><DataArray type="Float64" Name="temperature" format="ascii">{temps}</DataArray></PointData>
</Piece></UnstructuredGrid></VTKFile>
"""


def vtk_sim_cases(tmp):
    cases = []
    d = os.path.join(tmp, "vtk")
    os.makedirs(d, exist_ok=True)
    good = VTU.format(n=2, pts="0 0 0 0.001 0 0", temps="300 400")
    pieces = {
        "good": good, "empty": "", "not xml": "hello", "wrong type": good.replace("UnstructuredGrid\"", "PolyData\"", 1),
        "fewer points than declared": good.replace('NumberOfPoints="2"', 'NumberOfPoints="5"'),
        "huge point count": good.replace('NumberOfPoints="2"', 'NumberOfPoints="4000000000"'),
        "negative point count": good.replace('NumberOfPoints="2"', 'NumberOfPoints="-2"'),
        "no temperature": good.replace('Name="temperature"', 'Name="T"'), "nan temperature": good.replace("300 400", "nan 400"),
        "text temperature": good.replace("300 400", "hot cold"), "unknown type": good.replace('type="Float64" Name', 'type="Float128" Name'),
        "unknown format": good.replace('format="ascii">300', 'format="hex">300'),
        "bad base64": good.replace('format="ascii">300 400', 'format="binary">!!!!'),
        "appended without data": good.replace('format="ascii">300 400</DataArray>', 'format="appended" offset="0"/>'),
        "appended offset huge": good.replace('format="ascii">300 400</DataArray>', 'format="appended" offset="99999999"/>') .replace(
            "</VTKFile>", '<AppendedData encoding="raw">_abc</AppendedData></VTKFile>'),
        "zlib garbage": good.replace('byte_order="LittleEndian"', 'byte_order="LittleEndian" compressor="vtkZLibDataCompressor"').replace(
            'format="ascii">300 400', 'format="binary">AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA'),
        "components 0": good.replace('NumberOfComponents="3"', 'NumberOfComponents="0"'),
        "truncated": good[: len(good) // 2],
    }
    for name, text in pieces.items():
        sub = os.path.join(d, name.replace(" ", "_"))
        os.makedirs(sub, exist_ok=True)
        open(os.path.join(sub, "a.vtu"), "w").write(text)
        open(os.path.join(sub, "b.vtu"), "w").write(good)
        pvd = os.path.join(sub, "s.pvd")
        open(pvd, "w").write('<VTKFile type="Collection"><Collection><DataSet timestep="0" file="a.vtu"/>'
                             '<DataSet timestep="1" file="b.vtu"/></Collection></VTKFile>')
        cases.append(Case("import-vtk/simulate", "piece: " + name, ["import-vtk", pvd, "-o", os.path.join(sub, "t.h5")],
                          expect="ok" if name == "good" else "error", names=["a.vtu"]))
    collections = {
        "no datasets": "<VTKFile type=\"Collection\"><Collection></Collection></VTKFile>",
        "timestep nan": '<VTKFile type="Collection"><Collection><DataSet timestep="nan" file="a.vtu"/></Collection></VTKFile>',
        "timestep abc": '<VTKFile type="Collection"><Collection><DataSet timestep="abc" file="a.vtu"/></Collection></VTKFile>',
        "times decrease": '<VTKFile type="Collection"><Collection><DataSet timestep="1" file="a.vtu"/><DataSet timestep="0" file="b.vtu"/></Collection></VTKFile>',
        "file missing": '<VTKFile type="Collection"><Collection><DataSet timestep="0" file="none.vtu"/></Collection></VTKFile>',
        "file is the pvd": '<VTKFile type="Collection"><Collection><DataSet timestep="0" file="s.pvd"/></Collection></VTKFile>',
        "same file twice at one time": '<VTKFile type="Collection"><Collection><DataSet timestep="0" file="a.vtu"/><DataSet timestep="0" file="a.vtu"/></Collection></VTKFile>',
        "absolute path outside": '<VTKFile type="Collection"><Collection><DataSet timestep="0" file="/etc/passwd"/></Collection></VTKFile>',
        "not a collection": '<VTKFile type="UnstructuredGrid"></VTKFile>', "empty": "", "xml bomb": (
            '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
            '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">]>'
            '<VTKFile type="Collection"><Collection><DataSet timestep="0" file="&d;"/></Collection></VTKFile>'),
    }
    for name, text in collections.items():
        sub = os.path.join(d, "c_" + name.replace(" ", "_"))
        os.makedirs(sub, exist_ok=True)
        open(os.path.join(sub, "a.vtu"), "w").write(good)
        open(os.path.join(sub, "b.vtu"), "w").write(VTU.format(n=2, pts="0 0 0 0.001 0 0", temps="310 410"))
        pvd = os.path.join(sub, "s.pvd")
        open(pvd, "w").write(text)
        cases.append(Case("import-vtk/simulate", "collection: " + name, ["import-vtk", pvd, "-o", os.path.join(sub, "t.h5")],
                          expect="ok" if name == "times decrease" else "error",  # DataSets are ordered by timestep, as ParaView does
                          names=["s.pvd", "a.vtu", "none.vtu", "/etc/passwd"]))
    sub = os.path.join(d, "good")
    pvd = os.path.join(sub, "s.pvd")
    for flag, vals in {"--merge-tolerance": ["nan", "-1", "1e9"], "--length-scale": ["0", "nan", "-1"],
                       "--temperature-offset": ["nan", "inf"], "--array": [""]}.items():
        for v in vals:
            cases.append(Case("import-vtk/simulate", f"import-vtk {flag} {v}", ["import-vtk", pvd, flag, v, "-o", os.path.join(sub, "x.h5")],
                              names=[flag]))
    cases.append(Case("import-vtk/simulate", "import-vtk output is a directory", ["import-vtk", pvd, "-o", sub], names=[sub]))
    box = ["simulate", "--domain", "box", "--box-min", "0,0,0", "--box-max", "0.01,0.01,0.005", "--duration", "0.2", "-q"]
    o = lambda n: ["-o", os.path.join(d, f"sim_{n}.h5")]
    k = 0
    for flag, vals in {"--cell": ["0", "-1", "nan", "inf", "abc"], "--until": ["-1", "nan"], "--duration": ["0", "-1", "nan", "1e308"],
                       "--power": ["-1", "nan", "1e30"], "--speed": ["-1", "nan", "1e9"]}.items():
        for v in vals:
            k += 1
            cases.append(Case("import-vtk/simulate", f"simulate box {flag} {v}", box + [flag, v] + o(k), names=[flag]))
    for name, args in {"box inverted": ["--box-min", "0,0,0", "--box-max", "-1,-1,-1"], "box 1e6 m at 1 mm": ["--box-max", "1e6,1e6,1e6", "--cell", "0.001"],
                       "box nan corner": ["--box-max", "nan,1,1"], "box two values": ["--box-max", "1,1"]}.items():
        k += 1
        args2 = [a for a in box]
        for j in range(0, len(args), 2):
            if args[j] in args2:
                idx = args2.index(args[j])
                args2[idx + 1] = args[j + 1]
            else:
                args2 += [args[j], args[j + 1]]
        cases.append(Case("import-vtk/simulate", "simulate " + name, args2 + o(k), names=["--box-max", "--box-min", "cells"]))
    k += 1
    cases.append(Case("import-vtk/simulate", "simulate mesh missing", ["simulate", "--domain", "mesh", "--mesh", "/no/x.obj", "--duration", "1"] + o(k),
                      names=["/no/x.obj"]))
    k += 1
    cases.append(Case("import-vtk/simulate", "simulate mesh power 1e30 (refused or a clean numerical stop)",
                      ["simulate", "--domain", "mesh", "--mesh", os.path.join(ROOT, "data", "bunny.obj"), "--mesh-scale", "0.001",
                       "--cell", "0.004", "--duration", "0.5", "--power", "1e30", "--speed", "0.01", "-q"] + o(k), names=["--power", "CVODE"]))
    k += 1
    cases.append(Case("import-vtk/simulate", "simulate box valid", box + o(k), expect="ok"))
    return cases


def output_cases(tmp, cache):
    cases = []
    d = os.path.join(tmp, "out")
    os.makedirs(d, exist_ok=True)
    base = ["run", SMALL, "--set", "ground_truth.cache_dir=" + cache, "-q"]
    done = os.path.join(d, "done")
    stopped = os.path.join(d, "stopped")
    afile = os.path.join(d, "afile")
    open(afile, "w").write("x")

    def prepare_done():
        if not os.path.exists(os.path.join(done, "summary.json")):
            subprocess.run(EXE + base + ["--set", "run.end_time=12", "-o", done], capture_output=True)

    def prepare_stopped():
        shutil.rmtree(stopped, ignore_errors=True)
        subprocess.run(EXE + base + ["--set", "run.checkpoint_every=1", "--until", "20", "-o", stopped], capture_output=True)

    def edit_config():
        prepare_stopped()
        with open(os.path.join(stopped, "config.yaml"), "a") as f:
            f.write("\n# edited\nrun:\n  seed: 99\n")

    def drop_checkpoint():
        prepare_stopped()
        os.remove(os.path.join(stopped, "metrics.csv"))

    cases += [
        Case("output directories/resume/report", "-o onto a complete run", base + ["--until", "1", "-o", done], setup=prepare_done, names=[done]),
        Case("output directories/resume/report", "-o onto an interrupted run", base + ["--until", "1", "-o", stopped], setup=prepare_stopped,
             names=[stopped]),
        Case("output directories/resume/report", "-o onto a file", base + ["--until", "1", "-o", afile], names=[afile]),
        Case("output directories/resume/report", "-o under a file", base + ["--until", "1", "-o", afile + "/x"], names=[afile]),
        Case("output directories/resume/report", "-o unwritable (/proc)", base + ["--until", "1", "-o", "/proc/fieldsense"], names=["/proc/fieldsense"]),
        Case("output directories/resume/report", "name escaping runs/", ["run", SMALL, "--set", "ground_truth.cache_dir=" + cache, "--set",
                                                                            "name=../../escape", "-q", "--until", "1"], names=["name"], cwd=d),
        Case("output directories/resume/report", "name with a slash", ["run", SMALL, "--set", "ground_truth.cache_dir=" + cache, "--set", "name=a/b",
                                                                          "-q", "--until", "1"], names=["name"], cwd=d),
        Case("output directories/resume/report", "resume a complete run", ["run", "--resume", done], setup=prepare_done, names=[done]),
        Case("output directories/resume/report", "resume a missing dir", ["run", "--resume", os.path.join(d, "none")], names=["none"]),
        Case("output directories/resume/report", "resume a file", ["run", "--resume", afile], names=[afile]),
        Case("output directories/resume/report", "resume with CONFIG", ["run", SMALL, "--resume", stopped], setup=prepare_stopped, names=["--resume"]),
        Case("output directories/resume/report", "resume with --set", ["run", "--resume", stopped, "--set", "run.seed=3"], setup=prepare_stopped,
             names=["--resume"]),
        Case("output directories/resume/report", "resume after config.yaml edited", ["run", "--resume", stopped, "-q"], setup=edit_config,
             names=["config.yaml"]),
        Case("output directories/resume/report", "resume with metrics.csv deleted", ["run", "--resume", stopped, "-q"], setup=drop_checkpoint,
             names=["metrics.csv"]),
        Case("output directories/resume/report", "report of a missing dir", ["report", os.path.join(d, "none")], names=["none"]),
        Case("output directories/resume/report", "report of a non-run dir", ["report", d], names=[d]),
        Case("output directories/resume/report", "report of a file", ["report", afile], names=[afile]),
        Case("output directories/resume/report", "--until -1", base + ["--until", "-1", "-o", os.path.join(d, "u1")], names=["--until"]),
        Case("output directories/resume/report", "--until nan", base + ["--until", "nan", "-o", os.path.join(d, "u2")], names=["--until"]),
        Case("output directories/resume/report", "--realtime -1", base + ["--realtime", "-1", "-o", os.path.join(d, "u3")], names=["--realtime"]),
        Case("output directories/resume/report", "--realtime nan", base + ["--realtime", "nan", "-o", os.path.join(d, "u4")], names=["--realtime"]),
        Case("output directories/resume/report", "--overwrite with --resume", ["run", "--resume", stopped, "--overwrite"], setup=prepare_stopped,
             names=["--overwrite", "--resume"]),
        Case("output directories/resume/report", "compare seeds -1", ["compare", SMALL, "--seeds", "-1", "-o", os.path.join(d, "cmp")], names=["--seeds"]),
        Case("output directories/resume/report", "compare seeds 0", ["compare", SMALL, "--seeds", "0", "-o", os.path.join(d, "cmp2")], names=["--seeds"]),
        Case("output directories/resume/report", "compare unknown policy", ["compare", SMALL, "--policies", "best", "-o", os.path.join(d, "cmp3")],
             names=["best", "--policies"]),
        Case("output directories/resume/report", "report of a complete run", ["report", done], setup=prepare_done, expect="ok"),
    ]
    return cases


def hdf5_cases(tmp, cache):
    """Byte-flipped and truncated copies of the three HDF5 files a run reads:
    the truth table (ground_truth.file), the checkpoint and belief.h5 (resume)."""
    cases = []
    d = os.path.join(tmp, "h5")
    os.makedirs(d, exist_ok=True)
    base = ["run", SMALL, "--set", "ground_truth.cache_dir=" + cache, "-q"]
    ref = os.path.join(d, "ref")
    truths = [f for f in os.listdir(cache) if f.startswith("truth-") and f.endswith(".h5")]
    truth = os.path.join(cache, sorted(truths)[0]) if truths else None
    subprocess.run(EXE + base + ["--set", "run.checkpoint_every=1", "--until", "20", "-o", ref], capture_output=True)
    rng = random.Random(11)

    def damaged(src, dst, how, offset):
        data = bytearray(open(src, "rb").read())
        if how == "truncate":
            data = data[: max(1, int(len(data) * offset))]
        else:
            pos = int(len(data) * offset)
            for j in range(pos, min(len(data), pos + 16)):
                data[j] ^= 0xFF if how == "flip" else 0x5A
        open(dst, "wb").write(bytes(data))

    # References: the run on the undamaged table, and the undamaged run resumed.
    ref_truth = os.path.join(d, "ref_truth")
    if truth:
        subprocess.run(EXE + ["run", SMALL, "--set", "ground_truth.file=" + truth, "-q", "-o", ref_truth], capture_output=True)
    ref_resumed = os.path.join(d, "ref_resumed")
    shutil.copytree(ref, ref_resumed)
    subprocess.run(EXE + ["run", "--resume", ref_resumed, "-q"], capture_output=True)

    def same_metrics(a, b):
        def text(p):
            try:
                return open(os.path.join(p, "metrics.csv")).read()
            except OSError:
                return None
        return lambda: text(a) is not None and text(a) == text(b)

    spots = [0.0, 0.001, 0.003, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 0.99]
    for how in ["flip", "xor5a", "truncate"]:
        for off in spots:
            if how == "truncate" and off == 0.0:
                continue
            tag = {"flip": "16 bytes inverted", "xor5a": "16 bytes XOR 0x5a", "truncate": "cut"}[how] + f" at {off:.3f}"
            if truth:
                t = os.path.join(d, f"truth_{how}_{off}.h5")
                damaged(truth, t, how, off)
                out = os.path.join(d, f"rt_{how}_{off}")
                cases.append(Case("HDF5 files", "truth table " + tag,
                                  ["run", SMALL, "--set", "ground_truth.file=" + t, "-q", "-o", out],
                                  names=[t], expect="either", same=same_metrics(out, ref_truth)))
            for name in ["checkpoint.h5", "belief.h5"]:
                run = os.path.join(d, f"{name[:-3]}_{how}_{off}")

                def setup(run=run, name=name, how=how, off=off):
                    shutil.rmtree(run, ignore_errors=True)
                    shutil.copytree(ref, run)
                    damaged(os.path.join(ref, name), os.path.join(run, name), how, off)
                cases.append(Case("HDF5 files", f"{name} {tag} (resume)", ["run", "--resume", run, "-q"], setup=setup,
                                  names=[name], expect="either", same=same_metrics(run, ref_resumed)))
    return cases


def main():
    global EXE
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("exe")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="hostile-inputs")
    ap.add_argument("--family", action="append", default=[])
    a = ap.parse_args()
    EXE = [os.path.abspath(a.exe)]
    out = os.path.abspath(a.out)
    tmp = os.path.join(out, "work")
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    cache = os.path.join(out, "cache")
    os.makedirs(cache, exist_ok=True)
    print("hostile_inputs: the small scenario's ground truth into", cache, flush=True)
    subprocess.run(EXE + ["run", SMALL, "--set", "ground_truth.cache_dir=" + cache, "-q", "--until", "0.3", "-o",
                          os.path.join(tmp, "warm")], check=True, capture_output=True)
    cases = (config_cases(tmp, cache) + mesh_cases(tmp) + robot_cases() + vtk_sim_cases(tmp) + output_cases(tmp, cache)
             + hdf5_cases(tmp, cache))
    if a.family:
        cases = [c for c in cases if any(f in c.family for f in a.family)]
    print(f"hostile_inputs: {len(cases)} cases, {a.jobs} at a time", flush=True)
    # Cases with a setup share directories: run them one by one, after the rest.
    plain = [c for c in cases if not c.setup]
    staged = [c for c in cases if c.setup]
    results = {}
    with concurrent.futures.ThreadPoolExecutor(a.jobs) as pool:
        for k, (c, r) in enumerate(zip(plain, pool.map(lambda c: run_case(EXE[0], c), plain))):
            results[id(c)] = r
            if (k + 1) % 100 == 0:
                print(f"hostile_inputs: {k + 1} / {len(cases)}", flush=True)
    for c in staged:
        results[id(c)] = run_case(EXE[0], c)
    rows = []
    for c in cases:
        outcome, code, msg = results[id(c)]
        if c.expect == "either" and outcome in ("ok", "accepted"):
            # A flip in bytes never read, a shorter mesh: it still reads and the
            # command completes — with the undamaged input's results, if that is known.
            outcome = "ok" if (c.same is None or c.same()) else "accepted"
        rows.append((c.family, c.name, outcome, code, msg))
    with open(os.path.join(out, "cases.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["family", "case", "outcome", "exit", "message"])
        w.writerows(rows)
    families = []
    for r in rows:
        if r[0] not in families:
            families.append(r[0])
    kinds = ["error", "ok", "flawed", "accepted", "crash", "hang"]
    lines = ["| family | cases | " + " | ".join(kinds) + " |", "|---|---:|" + "---:|" * len(kinds)]
    for fam in families:
        fr = [r for r in rows if r[0] == fam]
        lines.append(f"| {fam} | {len(fr)} | " + " | ".join(str(sum(1 for r in fr if r[2] == k)) for k in kinds) + " |")
    lines.append(f"| **all** | {len(rows)} | " + " | ".join(str(sum(1 for r in rows if r[2] == k)) for k in kinds) + " |")
    bad = [r for r in rows if r[2] in ("flawed", "accepted", "crash", "hang")]
    lines.append("")
    for r in bad:
        lines.append(f"- **{r[2]}** ({r[0]}) {r[1]}: exit {r[3]}: {r[4]}")
    text = "\n".join(lines) + "\n"
    open(os.path.join(out, "summary.md"), "w").write(text)
    print(text)
    return 1 if bad else 0


EXE = []
if __name__ == "__main__":
    sys.exit(main())
