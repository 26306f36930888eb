"""`python -m hexdrake.rl`: runs hexdrake.commands.rl (this file only makes that name runnable)."""

import sys

from hexdrake.commands.rl import main

if __name__ == "__main__":
    sys.exit(main())
