"""``python -m mrcontrol``: the command line (:func:`mrcontrol.cli.main`)."""

import sys

from .cli import main

__all__: list[str] = []

if __name__ == "__main__":   # importing the module (the docs' API reference does) runs nothing
    sys.exit(main())
