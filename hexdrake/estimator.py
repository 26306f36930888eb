"""`python -m hexdrake.estimator`: runs hexdrake.commands.estimator (this module only makes that name runnable)."""

import sys

if __name__ == "__main__":
    from hexdrake.common.blas import pin_blas_kernel

    pin_blas_kernel()  # before numpy loads (hexdrake.common.blas): the fit's matrix products
    from hexdrake.commands.estimator import main

    sys.exit(main())
