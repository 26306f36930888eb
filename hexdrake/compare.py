"""`python -m hexdrake.compare`: runs hexdrake.commands.compare (this module only makes that name runnable)."""

import sys

if __name__ == "__main__":
    from hexdrake.common.blas import pin_blas_kernel

    pin_blas_kernel()  # before numpy loads (hexdrake.common.blas)
    # Imported here, not at the top: a process pool's spawned workers run this module again as `__mp_main__`,
    # and the command's imports would cost each of them a second or more for nothing.
    from hexdrake.commands.compare import main

    sys.exit(main())
