"""`python -m hexdrake.courses`: runs hexdrake.commands.courses (this module only makes that name runnable)."""

import sys

if __name__ == "__main__":
    from hexdrake.common.blas import pin_blas_kernel

    pin_blas_kernel()  # before numpy loads (hexdrake.common.blas)
    from hexdrake.commands.courses import main

    sys.exit(main())
