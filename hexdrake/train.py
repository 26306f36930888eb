"""`python -m hexdrake.train`: runs hexdrake.commands.train (this module only makes that name runnable)."""

import sys

from hexdrake.commands.train import main

if __name__ == "__main__":
    sys.exit(main())
