"""``python -m dem_static``: the ``dem-static`` command line."""

from .cli import entry

if __name__ == "__main__":
    entry()
