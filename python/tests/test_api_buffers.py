"""flexjoint.simulate's reuse of output memory and Config's caches (issue 12 speed work): a Run the caller
keeps is never written again; a dropped Run's block is reused; changing Config.data is always seen."""
import json

import numpy as np

import flexjoint
from flexjoint import api


def _cfg(**controller):
    return flexjoint.Config({"simulation": {"duration": 0.5}, "controller": {"kind": "adsc", **controller}})


def test_kept_runs_are_never_overwritten():
    a = flexjoint.simulate(_cfg())
    x_a = a.x.copy()
    b = flexjoint.simulate(_cfg(kind="dsc"))
    c = flexjoint.simulate(_cfg(kind="backstepping"))
    np.testing.assert_array_equal(a.x, x_a)
    assert not np.shares_memory(a.x, b.x) and not np.shares_memory(b.x, c.x)
    assert np.any(a.x != b.x) and np.any(b.x != c.x)


def test_dropped_run_block_is_reused_with_identical_results():
    cfg = _cfg()
    first = flexjoint.simulate(cfg)
    ref = {k: np.array(first[k]) for k in api.RUN_FIELDS}
    block_id = id(api._BLOCKS.by_n[cfg.n_samples][0])   # (the cache keeps it alive: the id stays its own)
    del first
    again = flexjoint.simulate(cfg)
    block = api._BLOCKS.by_n[cfg.n_samples][0]
    assert id(block) == block_id and np.shares_memory(again.x, block)
    for k in api.RUN_FIELDS:
        np.testing.assert_array_equal(again[k], ref[k])
    # every field is its own region of the block
    fields = [again[k] for k in api.RUN_FIELDS]
    for i, f in enumerate(fields):
        for g in fields[i + 1:]:
            assert not np.shares_memory(f, g)


def test_config_caches_follow_changes_of_data():
    cfg = _cfg()
    r1 = flexjoint.simulate(cfg)
    cfg.data["plant"]["Mgl"] = 7.0
    r2 = flexjoint.simulate(cfg)
    assert json.loads(r2.config)["plant"]["Mgl"] == 7.0 and json.loads(r1.config)["plant"]["Mgl"] == 5.0
    assert np.any(r1.x != r2.x)
    assert cfg.to_c()["plant.Mgl"] == 7.0
    np.testing.assert_array_equal(r2.x, flexjoint.simulate(flexjoint.Config(cfg.to_dict())).x)
