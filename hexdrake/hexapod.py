"""`python -m hexdrake.hexapod`: runs hexdrake.commands.hexapod (this module only makes that name runnable)."""

import sys

from hexdrake.commands.hexapod import main

if __name__ == "__main__":
    sys.exit(main())
