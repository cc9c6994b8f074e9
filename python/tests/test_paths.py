"""flexjoint.get_include() / get_library(): the header and the library a C user compiles against."""
import ctypes
import re
from pathlib import Path

import flexjoint
from flexjoint import _lib


def test_get_include_holds_the_c_header_of_the_loaded_abi():
    header = Path(flexjoint.get_include()) / "flexjoint" / "c" / "flexjoint.h"
    text = header.read_text()
    m = re.search(r"^#define FJ_ABI_VERSION (\d+)", text, re.M)
    assert m and int(m.group(1)) == _lib.ABI_VERSION == _lib.fj_abi_version()
    assert (Path(flexjoint.get_include()) / "flexjoint" / "flexjoint.hpp").is_file()


def test_get_library_is_the_loaded_file():
    path = Path(flexjoint.get_library())
    assert path.is_file() and path.is_absolute()
    other = ctypes.CDLL(str(path))
    other.fj_version.restype = ctypes.c_char_p
    assert other.fj_version().decode() == flexjoint.library_version()
