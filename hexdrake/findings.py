"""`python -m hexdrake.findings`: runs hexdrake.commands.findings (this module only makes that name runnable)."""

import sys

from hexdrake.commands.findings import main

if __name__ == "__main__":
    sys.exit(main())
