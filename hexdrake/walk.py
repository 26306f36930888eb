"""`python -m hexdrake.walk`: runs hexdrake.commands.walk (this module only makes that name runnable)."""

import sys

from hexdrake.commands.walk import main

if __name__ == "__main__":
    sys.exit(main())
