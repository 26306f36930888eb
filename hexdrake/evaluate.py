"""`python -m hexdrake.evaluate`: runs hexdrake.commands.evaluate (this module only makes that name runnable)."""

import sys

from hexdrake.commands.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
