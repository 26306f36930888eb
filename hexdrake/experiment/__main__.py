"""`python -m hexdrake.experiment`: runs hexdrake.commands.experiment (this file only makes that name runnable)."""

import sys

from hexdrake.commands.experiment import main

if __name__ == "__main__":
    sys.exit(main())
