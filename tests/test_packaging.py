"""What `pip install .` ships: the packages setup.py finds and the asset files pyproject.toml
declares. A folder of modules without an `__init__.py` or an asset file not declared is left out
of the wheel, while the editable install of `make test` still finds it. These are the fast
checks of that; `.ci/check_wheel` installs the wheel and runs it."""

import tomllib
from pathlib import Path

from mg_envs.cage_reach.scene_generator import SCENE_DIR
from mg_envs.cage_reach.scenes import BUNDLED_SCENES
from mg_envs.robots import ASSETS, ROBOTS

ROOT = Path(__file__).resolve().parents[1]
SETUPTOOLS = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def package_folder(package: str) -> Path:
    mapped = SETUPTOOLS.get("package-dir", {})
    return ROOT / mapped[package] if package in mapped else ROOT.joinpath(*package.split("."))


TOPS = ("mg_envs", "mg_policies", "training")


def found_packages() -> set[str]:
    """The packages setup.py gives setuptools."""
    from setuptools import find_packages

    return {*find_packages(where=str(ROOT), include=[f"{top}*" for top in TOPS]), "mg_envs.assets"}


def test_every_folder_of_modules_is_a_package_that_ships():
    folders = {path.parent for top in TOPS for path in (ROOT / top).rglob("*.py") if "__pycache__" not in path.parts}
    modules = {".".join(folder.relative_to(ROOT).parts) for folder in folders}
    assert modules - found_packages() == set(), "a folder of modules without an __init__.py is left out of the wheel"
    assert all((package_folder(package) / "__init__.py").is_file() for package in found_packages())


def test_assets_is_the_checkouts_assets_folder():
    """In the editable install, so that the scene generator rewrites the committed scenes."""
    assert ASSETS == package_folder("mg_envs.assets") == ROOT / "assets"
    assert SCENE_DIR == ROOT / "assets" / "cage_scenes"


def test_every_asset_file_and_every_file_the_robots_and_scenes_read_is_package_data():
    folder = package_folder("mg_envs.assets")
    shipped = {
        path.relative_to(folder).as_posix()
        for pattern in SETUPTOOLS["package-data"]["mg_envs.assets"]
        for path in folder.glob(pattern)
        if path.is_file()
    }
    present = {
        path.relative_to(folder).as_posix()
        for path in folder.rglob("*")
        if path.is_file() and path.suffix not in (".py", ".pyc")
    }
    assert present - shipped == set()
    specs = list(ROBOTS.values()) + [spec.attach for spec in ROBOTS.values() if spec.attach]
    read = {name for spec in specs for name in (spec.mjcf, spec.spheres) if name}
    read |= {(SCENE_DIR / f"{scene}.json").relative_to(ASSETS).as_posix() for scene in BUNDLED_SCENES}
    assert read - shipped == set()
