"""`python -m hexdrake.terrain`: runs hexdrake.commands.terrain (this module only makes that name runnable)."""

import sys

from hexdrake.commands.terrain import main

if __name__ == "__main__":
    sys.exit(main())
