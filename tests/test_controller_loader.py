"""controller/loader.py: a controller by module:factory or file.py:factory, and every way that fails."""
import hashlib
import textwrap

import pytest

from controller.follower import Follower
from controller.loader import BUILT_IN, ControllerLoadError, load, resolve
from controller.params import preset

PARAMS = preset("flown2019")


def _file(tmp_path, text, name="mine.py"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


GOOD = """
    class Mine:
        def __init__(self, params=None):
            self.params = params
        def reset(self):
            pass
        def step(self, frame, t_s):
            return (0.5, 0.5)

    def make(params):
        return Mine(params)

    def bare():
        return Mine()
"""


def test_a_file_factory_gets_the_params_and_the_spec_its_file_and_hash(tmp_path):
    path = _file(tmp_path, GOOD)
    controller, spec = load(f"{path}:make", PARAMS)
    assert controller.params is PARAMS and controller.step(None, 0.0) == (0.5, 0.5)
    assert spec.source_file == str(path) and spec.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert spec.summary() == {"controller": f"{path}:make", "controller_file": str(path),
                              "controller_sha256": spec.sha256}


def test_a_factory_without_arguments_and_a_relative_path(tmp_path, monkeypatch):
    _file(tmp_path, GOOD)
    monkeypatch.chdir(tmp_path)
    controller, spec = load("mine.py:bare", PARAMS)
    assert controller.params is None and spec.spec == f"{tmp_path / 'mine.py'}:bare"


def test_the_built_in_by_module_name():
    controller, spec = load(BUILT_IN, PARAMS)
    assert isinstance(controller, Follower) and controller.params == PARAMS
    assert spec.source_file.endswith("controller/follower.py") and len(spec.sha256) == 64


@pytest.mark.parametrize("text, files, words", [
    ("mine.py", {}, "expected module:factory"),
    ("mine.py:", {}, "expected module:factory"),
    ("absent.py:make", {}, "no such file"),
    ("no_such_module_xyz:make", {}, "no module named 'no_such_module_xyz'"),
    ("mine.py:make", {"mine.py": "def make(:\n"}, "mine.py:1: SyntaxError"),
    ("mine.py:make", {"mine.py": "import no_such_dependency_xyz\n"}, "ModuleNotFoundError"),
    ("mine.py:make", {"mine.py": "raise SystemExit(3)\n"}, "SystemExit"),
    ("mine.py:other", {"mine.py": textwrap.dedent(GOOD)}, "no callable 'other'"),
    ("mine.py:make", {"mine.py": "def make(params):\n    return 42\n"}, "returned a int, not a controller"),
    ("mine.py:make", {"mine.py": "def make(params):\n    raise KeyError('gain')\n"},
     "the factory raised KeyError: 'gain'"),
    ("mine.py:make", {"mine.py": "def make(a, b):\n    pass\n"}, "must take no argument or one"),
    ("mine.py:make", {"mine.py": "class make:\n    step = 3\n"}, "not a controller"),
])
def test_every_failure_is_one_line_naming_the_controller(tmp_path, monkeypatch, text, files, words):
    for name, body in files.items():
        (tmp_path / name).write_text(body)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ControllerLoadError) as err:
        load(text, PARAMS)
    message = str(err.value)
    assert words in message and "\n" not in message and message.startswith("controller ")
    assert text.partition(":")[0].removesuffix(".py") in message


def test_a_file_is_executed_afresh_on_each_load(tmp_path):
    path = _file(tmp_path, "COUNT = []\nCOUNT.append(1)\nclass C:\n    def step(self, f, t): return (len(COUNT), 0)\n"
                           "def make():\n    return C()\n")
    first, _ = load(f"{path}:make", PARAMS)
    second, _ = load(f"{path}:make", PARAMS)
    assert first.step(None, 0) == second.step(None, 0) == (1, 0)


def test_resolve_refuses_what_is_not_text():
    with pytest.raises(ControllerLoadError, match="expected a string"):
        resolve(3)
