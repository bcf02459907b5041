"""pyproject.toml installs every package of the source tree, under hrg_symbolic only."""
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_source_package_is_installed_inside_hrg_symbolic():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    dirs = {name: ROOT / conf.get("package-dir", {}).get(name, name.replace(".", "/"))
            for name in conf["packages"]}
    assert all(name == "hrg_symbolic" or name.startswith("hrg_symbolic.") for name in dirs)
    for name, d in dirs.items():            # each entry is a real package folder
        assert (d / "__init__.py").is_file(), name
    # every sub-package of hrg_symbolic/ is listed (else pip install . silently drops it)
    for init in (ROOT / "hrg_symbolic").rglob("__init__.py"):
        sub = ".".join(init.parent.relative_to(ROOT).parts)
        assert sub in dirs, f"{sub} is not in [tool.setuptools] packages"
    # the top-level folders are installed inside the package, never as top-level names
    assert dirs["hrg_symbolic.derivations"] == ROOT / "derivations"
    assert dirs["hrg_symbolic.paper_check"] == ROOT / "paper_check"
