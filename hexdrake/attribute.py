"""`python -m hexdrake.attribute`: runs hexdrake.commands.attribute (this module only makes that name runnable)."""

import sys

from hexdrake.commands.attribute import main

if __name__ == "__main__":
    sys.exit(main())
