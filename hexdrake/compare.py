"""`python -m hexdrake.compare`: runs hexdrake.commands.compare (this module only makes that name runnable)."""

import sys

from hexdrake.commands.compare import main

if __name__ == "__main__":
    sys.exit(main())
