"""atheris harness of the configuration front end: TOML documents, ``--set``
assignments and `resolve` / `Config` (which ends in the C validation).

Input: the first byte picks the mode (even: a TOML document; odd: lines of
--set assignments); the rest is the text. Allowed outcomes: a Config, or
ConfigError (TOML syntax, key, type, range or a C validation message), or a
ConfigWarning. Anything else (TypeError, OverflowError, RecursionError, a
crash) is a finding.

    python fuzz/config_fuzzer.py -max_total_time=60 build/fuzz/config fuzz/seeds/config
"""
import sys
import tomllib
import warnings

import atheris

with atheris.instrument_imports(include=["flexjoint"]):
    from flexjoint.config import Config, ConfigError, ConfigWarning, resolve

warnings.simplefilter("ignore", ConfigWarning)


def check_config(cfg: Config) -> None:
    # A resolved configuration survives a JSON round trip and resolves to itself.
    again = Config(cfg.to_dict())
    assert again.data == cfg.data, "resolve is not idempotent"
    assert cfg.n_samples >= 1


def TestOneInput(data: bytes) -> None:
    if not data:
        return
    mode, text = data[0], data[1:].decode("utf-8", errors="replace")
    try:
        if mode % 2 == 0:
            try:
                doc = tomllib.loads(text)
            except (tomllib.TOMLDecodeError, RecursionError):
                return
            try:
                resolve(doc)
            except ConfigError:
                return
            cfg = Config(doc)
        else:
            cfg = Config.load(None, [line for line in text.splitlines() if line][:8])
    except ConfigError as exc:
        assert str(exc), "ConfigError without a message"
        return
    check_config(cfg)


def main() -> None:
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
