"""The documentation matches the repository.

* every file shipped in ``config/`` is listed in docs/file-formats.md and
  loads as what it is (model file, load file against the model it belongs
  to, body-motion CSV, the ROS parameters file);
* every ``docs/...`` path named in the package, tests, benchmarks, scripts,
  the README and the docs exists, and every relative Markdown link in the
  README and docs/ resolves;
* no tracked text file names a path on the development machine (outside
  the repository) or the reference notes beside it;
* the README is a front page (at most 260 lines) and lists every node
  parameter.
"""

from __future__ import annotations

import re
import subprocess

import pytest
import yaml

from conftest import REPO

CONFIG = REPO / "config"
FORMATS_DOC = REPO / "docs" / "file-formats.md"
README = REPO / "README.md"

#: text files whose contents are checked (by suffix)
TEXT_SUFFIXES = {".py", ".md", ".sh", ".yaml", ".yml", ".txt", ".cfg", ".xml", ".csv",
                 ".toml", ".json", ".launch", ""}


def _tracked_files():
    """Files of the checkout: git's tracked and untracked-but-not-ignored
    files when this is a git checkout, else every file below REPO (outside
    caches)."""
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                             cwd=REPO, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        out = None
    if out is not None and out.returncode == 0 and out.stdout.strip():
        files = [REPO / line for line in out.stdout.splitlines() if line]
    else:
        files = [p for p in REPO.rglob("*") if p.is_file()
                 and not any(part in ("__pycache__", ".git", ".venv", "build", "install", "log")
                             for part in p.relative_to(REPO).parts)]
    return sorted(p for p in files if p.is_file())


def _text_files(roots=None):
    for p in _tracked_files():
        rel = p.relative_to(REPO)
        if roots is not None and not (rel.parts[0] in roots or str(rel) in roots):
            continue
        if p.suffix not in TEXT_SUFFIXES or p.stat().st_size > 2_000_000:
            continue
        try:
            yield rel, p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue


# ---------------------------------------------------------------- configs
CONFIG_FILES = sorted(p.name for p in CONFIG.iterdir() if p.is_file() and not p.name.startswith("."))


def test_config_folder_is_not_empty():
    assert len(CONFIG_FILES) >= 21


@pytest.mark.parametrize("name", CONFIG_FILES)
def test_config_file_is_listed_in_file_formats(name):
    text = FORMATS_DOC.read_text()
    assert f"`{name}`" in text, (
        f"config/{name} is not listed in docs/file-formats.md (the table of shipped files)")


def _is_model(data) -> bool:
    return isinstance(data, dict) and "members" in data


def _model_of(path):
    """The model file a load file belongs to: the first config/<x>.yaml
    named in its header comment that is a model file."""
    header = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        header.append(line)
    for name in re.findall(r"config/([\w.\-]+\.yaml)", "\n".join(header)):
        cand = CONFIG / name
        if cand.is_file() and _is_model(yaml.safe_load(cand.read_text())):
            return cand
    return None


@pytest.mark.parametrize("name", CONFIG_FILES)
def test_config_file_loads(name):
    path = CONFIG / name
    if path.suffix == ".csv":
        from strainbeam_ros.node.motion_schedule import read_motion_csv
        table = read_motion_csv(path)
        assert len(table.t) > 1
        return
    assert path.suffix == ".yaml", f"config/{name}: no check for this kind of file"
    data = yaml.safe_load(path.read_text())
    assert isinstance(data, dict), f"config/{name}: not a YAML mapping"
    if _is_model(data):
        from strainbeam_ros.formats.model_file import load_model
        model = load_model(path)
        assert model.n_elements > 0
        return
    if "analysis" in data and ("matrix" in data or "cases" in data):
        from strainbeam_ros.campaign.cases import expand_cases, validate_cases
        from strainbeam_ros.campaign.spec import load_campaign
        camp = load_campaign(path)             # a campaign file (docs/campaigns.md)
        cases = expand_cases(camp)
        assert cases
        validate_cases(camp, cases)
        return
    ros = [v for v in data.values() if isinstance(v, dict) and "ros__parameters" in v]
    if ros:
        from strainbeam_ros.node import params
        given = ros[0]["ros__parameters"]
        unknown = sorted(set(given) - set(params.PARAM_NAMES) - {"use_sim_time"})
        assert not unknown, f"config/{name}: unknown parameters {unknown}"
        values = params.defaults()
        values.update(given)
        assert params.validate(values) == []
        # it lists every parameter (string arrays without a default, gauges and
        # trim_controls, only as comments: an empty list has no ROS type)
        lists = {p.name for p in params.TABLE if p.default is None}
        missing = sorted(set(params.PARAM_NAMES) - set(given) - lists)
        assert not missing, f"config/{name}: parameters not listed {missing}"
        return
    from strainbeam_ros.formats.load_file import load_loads
    from strainbeam_ros.formats.model_file import load_model
    model_path = _model_of(path)
    assert model_path is not None, (
        f"config/{name}: a load file whose header names no config/<model>.yaml")
    loads = load_loads(path, load_model(model_path))
    assert (loads.point or loads.distributed or loads.body_motion is not None
            or getattr(loads, "gusts", None) or getattr(loads, "flaps", None))


# ---------------------------------------------------------------- paths
DOC_PATH = re.compile(r"(?<![\w./\-])docs/[\w./\-]*")
ROOTS = ("strainbeam_ros", "test", "bench", "scripts", "docs", "README.md", "CHANGELOG.md")


def _named_doc_paths():
    found = {}
    for rel, text in _text_files(ROOTS):
        for m in DOC_PATH.finditer(text):
            p = m.group(0).split("#")[0].rstrip(".,:;)")
            found.setdefault(p, str(rel))
    return found


def test_docs_paths_named_anywhere_exist():
    named = _named_doc_paths()
    assert "docs/theory/equations-of-motion.md" in named      # the scan finds them
    missing = {p: where for p, where in named.items() if not (REPO / p).exists()}
    assert not missing, f"docs paths that do not exist (path: first file naming it): {missing}"


SEC_CITE = re.compile(r"docs/theory/([\w\-]+\.md)`*\s+Secs?\.\s+(\d+)(?:\s*-\s*(\d+))?")


def test_cited_theory_sections_exist():
    """``docs/theory/<page>.md Sec. n`` (or ``Secs. m-n``) names a numbered
    section ``## n. ...`` of that page."""
    bad = []
    cited = 0
    for rel, text in _text_files(ROOTS):
        for m in SEC_CITE.finditer(text.replace("\n", " ")):
            page = REPO / "docs" / "theory" / m.group(1)
            lo = int(m.group(2))
            hi = int(m.group(3) or lo)
            heads = (set(re.findall(r"^## (\d+)\.", page.read_text(), re.M))
                     if page.is_file() else set())
            cited += 1
            for n in range(lo, hi + 1):
                if str(n) not in heads:
                    bad.append(f"{rel}: {m.group(0)} (no '## {n}.' in {m.group(1)})")
    assert cited > 10
    assert not bad, bad


MD_LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_relative_markdown_links_resolve():
    bad = []
    for rel, text in _text_files(("docs", "README.md", "CHANGELOG.md")):
        if rel.suffix != ".md":
            continue
        for target in MD_LINK.findall(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            path = target.split("#")[0]
            if not (REPO / rel.parent / path).exists():
                bad.append(f"{rel}: {target}")
    assert not bad, bad


#: paths on the development machine: its work tree, home directories and
#: the reference notes kept beside the repository.  Standard locations a
#: user has too (/opt/ros/jazzy, /usr/bin/python3, /tmp in examples) and
#: ROS names (/diagnostics, /clock) are not paths outside the repository.
#: (built from parts, so that this file names none of them itself)
_ROOTS = ("work", "home", "root", "Users", "mnt")
MACHINE_PATH = re.compile("(" + "|".join(f"/{d}/" for d in _ROOTS)
                          + "|" + re.escape("..") + "/shared|shared" + "/reference)")


def test_no_path_outside_the_repository():
    hits = []
    for rel, text in _text_files():
        for i, line in enumerate(text.splitlines(), 1):
            if MACHINE_PATH.search(line):
                hits.append(f"{rel}:{i}: {line.strip()[:100]}")
    assert not hits, hits


# ---------------------------------------------------------------- README
def test_readme_is_a_front_page():
    lines = README.read_text().splitlines()
    assert len(lines) <= 260, f"README.md has {len(lines)} lines; move details to docs/"
    text = "\n".join(lines)
    # the two commands, exactly as .ci/run and newcomers use them
    assert "bash scripts/demo.sh" in text and "bash scripts/test.sh" in text
    assert "not there yet" not in text


def test_readme_lists_every_node_parameter():
    from strainbeam_ros.node import params
    text = README.read_text()
    missing = [n for n in params.PARAM_NAMES if f"`{n}`" not in text]
    assert not missing, f"README parameter table misses {missing}"


def test_message_packages_are_declared_and_documented():
    """Every ROS interface package the node imports (``*_msgs``,
    ``std_srvs``, ``rcl_interfaces``) is an exec_depend of package.xml and
    has its line in docs/dependencies.md (nav_msgs came with free flight
    and was missing from the table)."""
    used = set()
    for f in (REPO / "strainbeam_ros").rglob("*.py"):
        used |= set(re.findall(r"^\s*(?:from|import) (\w+_msgs|std_srvs|rcl_interfaces)\b",
                               f.read_text(encoding="utf-8"), re.M))
    assert "sensor_msgs" in used and "nav_msgs" in used          # the pattern finds them
    xml = (REPO / "package.xml").read_text(encoding="utf-8")
    deps = set(re.findall(r"<exec_depend>([\w-]+)</exec_depend>", xml))
    doc = (REPO / "docs" / "dependencies.md").read_text(encoding="utf-8")
    assert sorted(used - deps) == [], "imported but not in package.xml"
    assert sorted(p for p in used if f"`{p}`" not in doc) == [], \
        "imported but not in docs/dependencies.md"
