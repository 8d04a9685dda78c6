"""The Gymnasium environments (symgame.env) and the shield's guarantee, by Monte-Carlo runs."""

from __future__ import annotations

import functools
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.stats import beta

import lang
from conftest import ROOT
from symgame.env import ENV_ID, ScenarioEnv, ShieldedEnv
from symgame.explicit.engine import ExplicitEngine
from symgame.progress import Progress
from symgame.results import SolveOptions
from symgame.shield import observation_from_gym
from symgame.viz import frame as fr

TINY = ROOT / "examples/tiny_3x3.sg"
SC1 = ROOT / "examples/sc1_grid.sg"
ALPHA = 1e-3  # each Monte-Carlo check may fail by chance with probability at most this


def clopper_pearson(k: int, n: int, alpha: float = ALPHA) -> tuple[float, float]:
    """Return the two-sided ``1 - alpha`` Clopper-Pearson interval of ``k`` successes in ``n``."""
    lo = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lo, hi


def run(env, policy, episodes: int, seed: int = 0) -> int:
    """Return the number of episodes that reach the goal under ``policy(obs, info, rng)``."""
    rng = np.random.default_rng(seed)
    wins = 0
    for ep in range(episodes):
        obs, info = env.reset(seed=seed * 100_000 + ep)
        while True:
            obs, reward, term, trunc, info = env.step(policy(obs, info, rng))
            if term or trunc:
                break
        wins += int(info["is_success"])
        assert reward == float(info["is_success"])
    return wins


def uniform(obs, info, rng) -> int:
    return int(rng.integers(3))


@functools.lru_cache(maxsize=None)
def shielded(path, p, constants=None, refinement=None) -> ShieldedEnv:
    return ShieldedEnv.from_scenario(path, p, constants=dict(constants or ()), refinement=refinement, max_steps=400)


def test_check_env_passes():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # check_env's notes on wrappers and specs
        check_env(ScenarioEnv(TINY))
        check_env(ScenarioEnv(SC1, constants={"W": 5, "H": 4}, render_mode="rgb_array"))
        check_env(shielded(TINY, 0.8))
        env = gymnasium.make(ENV_ID, path_or_scenario=str(TINY), render_mode="rgb_array")
        check_env(env.unwrapped)
    assert isinstance(env.unwrapped, ScenarioEnv)


def test_spaces_observation_and_info():
    env = ScenarioEnv(SC1, constants={"W": 5, "H": 5})
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert list(obs["robot"]) == [0, 0, 1] and list(obs["movers"]) == [25]  # start (0, 0) E, the mover far
    assert info["robot"] == (0, 0, "E") and info["movers"] == [(4, 4)]
    obs, _, term, trunc, info = env.step(0)
    assert list(obs["robot"]) == [1, 0, 1] and not term and not trunc
    assert len(info["trace"]) == 2 and info["trace"][0].turn == 1 and info["trace"][1].turn == 0
    mx, my = info["movers"][0]
    assert abs(mx - 4) + abs(my - 4) == 1  # the mover moved to a neighbour
    assert observation_from_gym(obs, 5, 5) == info["trace"][-1]
    env.step(1)  # left: face N at (1, 0)
    obs, *_ , info = env.step(0)  # fwd off the grid: R stays, the mask said so
    assert list(obs["robot"])[:2] == [1, 0] and list(info["action_mask"]) == [0, 1, 1]


def test_truncation_goal_and_collision():
    env = ScenarioEnv(SC1, constants={"W": 5, "H": 5}, max_steps=3)
    env.reset(seed=1)
    results = [env.step(1) for _ in range(3)]
    assert results[-1][3] and not results[-1][2]  # truncated after 3 steps, not terminated
    with pytest.raises(RuntimeError):
        env.step(1)
    # collision: a mover next to R on a 1-row corridor
    scen = lang.load_string("grid 3 x 1; robot at (0, 0) facing E; goal (2, 0); mover M at (1, 0); view 1;")
    env = ScenarioEnv(scen)
    env.reset(seed=0)
    _, reward, term, _, info = env.step(0)  # R steps onto the mover's cell
    assert term and reward == 0.0 and not info["is_success"]
    scen = lang.load_string("grid 2 x 1; robot at (0, 0) facing E; goal (1, 0); mover M at (1, 0); view 1;")
    env = ScenarioEnv(scen)
    env.reset(seed=0)
    _, reward, term, _, info = env.step(0)  # goal and collision at once: success (semantics section 3)
    assert term and reward == 1.0 and info["is_success"]


def test_environment_matches_the_model():
    """The game strategy run in the environment succeeds as often as its exact lifted value says."""
    scenario = lang.load_file(SC1, {"W": 4, "H": 4})
    res = ExplicitEngine().solve(scenario, SolveOptions(mdp=False, naive=False), Progress(stream=None))
    table = res.strategy.observation_table().table
    moves = {"fwd": 0, "left": 1, "right": 2}

    def strategy(obs, info, rng):
        o = observation_from_gym(obs, 4, 4)
        return moves[table[(o.robot, o.movers)]]

    n = 200
    k = run(ScenarioEnv(scenario, max_steps=400), strategy, n, seed=11)
    lo, hi = clopper_pearson(k, n)
    assert lo <= res.lifted.value <= hi, (k / n, res.lifted.value)


@pytest.mark.parametrize("path,p,constants", [
    (TINY, 0.8, None), pytest.param(SC1, 0.8, (("W", 5), ("H", 5)), marks=pytest.mark.slow)])
def test_random_agent_under_the_shield_gets_the_guarantee(path, p, constants):
    env = shielded(path, p, constants)
    assert env.shield.guaranteed >= p
    n = 200
    k = run(env, uniform, n, seed=1)
    lo, hi = clopper_pearson(k, n)
    assert hi >= env.shield.guaranteed, (k / n, env.shield.guaranteed)
    # the same agent without the shield
    bare = ScenarioEnv(path, constants=dict(constants or ()), max_steps=100)
    k0 = run(bare, uniform, 100, seed=2)
    assert clopper_pearson(k0, 100)[1] < env.shield.guaranteed - 0.3, k0 / 100


def test_shielded_env_replaces_and_reports():
    env = shielded(SC1, 0.8, (("W", 5), ("H", 5)))
    obs, info = env.reset(seed=0)
    mask = info["action_mask"]
    assert list(mask) == [1, 0, 0]  # at the start only fwd keeps 0.8 (measured: docs/python.md)
    obs, _, _, _, info = env.step(2)
    assert info["shield"]["replaced"] and info["shield"]["requested"] == 2 and info["shield"]["action"] == 0
    assert list(obs["robot"])[:2] == [1, 0]
    with pytest.raises(Exception):
        ShieldedEnv(ScenarioEnv(TINY), env.shield)  # another scenario's shield


@pytest.mark.slow
@pytest.mark.parametrize("path,p,constants,refinement", [
    (ROOT / "examples/sc2_cross.sg", 0.5, (("N", 8),), None),
    (ROOT / "examples/sc5_corridor.sg", 0.5, (("L", 8),), "regions"),
    (ROOT / "examples/sc2_cross.sg", 0.4, (("N", 6),), "components"),
])
def test_shield_guarantee_more_examples(path, p, constants, refinement):
    env = shielded(path, p, constants, refinement)
    n = 1000
    k = run(env, uniform, n, seed=3)
    assert clopper_pearson(k, n)[1] >= env.shield.guaranteed, (k / n, env.shield.guaranteed)
    bare = ScenarioEnv(path, constants=dict(constants), max_steps=400)
    k0 = run(bare, uniform, 300, seed=4)
    assert clopper_pearson(k0, 300)[1] < clopper_pearson(k, n)[0] - 0.2, (k0 / 300, k / n)


def _tile(img: np.ndarray, px: int, x: int, y: int) -> np.ndarray:
    """Return the ``(px, px, 3)`` pixels of cell ``(x, y)`` (geometry of symgame.viz.frame)."""
    return img[y * px:(y + 1) * px, x * px:(x + 1) * px]


def test_rgb_frame_shows_robot_movers_and_view():
    env = ScenarioEnv(SC1, constants={"W": 6, "H": 5}, render_mode="rgb_array", cell_px=20)
    _, info = env.reset(seed=0)
    for a in (0, 2, 0):  # fwd, turn right to S, fwd: R at (1, 1) facing S
        _, _, term, _, info = env.step(a)
        assert not term
    img = env.render()
    assert img.shape == (5 * 20, 6 * 20, 3) and img.dtype == np.uint8
    x, y, h = info["robot"]
    heading = "NESW".index(h)
    # R's cell: exactly the triangle of its heading in R's colour, and no other heading's
    robot = np.all(_tile(img, 20, x, y) == fr.ROBOT, axis=-1)
    assert np.array_equal(robot, fr.robot_mask(20, heading))
    assert not np.array_equal(robot, fr.robot_mask(20, (heading + 1) % 4))
    # the mover where it really is: a disc at its cell's centre
    mx, my = info["movers"][0]
    assert (mx, my) != (x, y) and tuple(img[fr.cell_pixel(20, mx, my)]) == fr.MOVER
    # seen and unseen cells, by the relation the observations use (not the one the picture reads)
    world = env.world
    F = world.grid.n_free
    seen = env.tables.visible(np.full(F, world.grid.index((x, y))), np.arange(F))
    goals = set(env.scenario.robot.goals)
    colours = {}
    for c, (cx, cy) in enumerate(world.grid.free_cells.tolist()):
        if (cx, cy) in goals or (cx, cy) in ((x, y), (mx, my)):
            continue
        colours[bool(seen[c])] = tuple(img[fr.cell_pixel(20, cx, cy, 0.15, 0.15)])
        assert colours[bool(seen[c])] == (fr.VIEW if seen[c] else fr.FREE), (cx, cy)
    assert set(colours) == {True, False}  # both kinds were checked
    assert ScenarioEnv(TINY).render() is None


def test_frame_size_and_bad_cell_px():
    assert ScenarioEnv(TINY, render_mode="rgb_array").render().shape == (3 * 32, 3 * 32, 3)  # MiniGrid's 32
    big = ScenarioEnv(SC1, constants={"W": 50, "H": 20}, render_mode="rgb_array")
    big.reset(seed=0)
    assert big.render().shape == (20 * 16, 50 * 16, 3)  # cells shrink to keep the frame 800 wide
    with pytest.raises(ValueError, match="cell_px"):
        ScenarioEnv(TINY, cell_px=0)


def test_frames_need_no_matplotlib(tmp_path):
    # matplotlib and pillow that cannot be imported, first on the path (the gym extra has neither)
    for name in ("matplotlib", "PIL"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text("raise ImportError('blocked for the test')\n")
    code = ("import sys\n"
            f"sys.path.insert(0, {str(tmp_path)!r})\n"
            "try:\n    import matplotlib\nexcept ImportError:\n    pass\nelse:\n    raise SystemExit('not blocked')\n"
            "from symgame.env import ScenarioEnv\n"
            f"env = ScenarioEnv({str(TINY)!r}, render_mode='rgb_array', cell_px=10); env.reset(seed=0)\n"
            "img = env.render()\n"
            "print(img.shape, img.dtype, 'matplotlib' in sys.modules and sys.modules['matplotlib'] is not None)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["(30,", "30,", "3)", "uint8", "False"]


def test_missing_gymnasium_names_the_extra():
    code = "import sys; sys.modules['gymnasium'] = None\nimport symgame.env"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode != 0 and "pip install 'symgame[gym]'" in proc.stderr.splitlines()[-1]


def test_two_movers_shielded():
    """Two movers: the trace has three observations and the shield follows it; the guarantee holds."""
    scen = lang.load_string("grid 3 x 3; robot at (0, 0) facing E; goal (2, 2); mover A at (2, 2); "
                            "mover B at (0, 2); view 1;")
    env = ShieldedEnv.from_scenario(scen, 0.2, max_steps=200)
    _, info = env.reset(seed=0)
    _, _, term, _, info = env.step(int(np.flatnonzero(info["action_mask"])[0]))
    assert term or len(info["trace"]) == 3
    n = 150
    k = run(env, uniform, n, seed=5)
    assert clopper_pearson(k, n)[1] >= env.shield.guaranteed > 0
