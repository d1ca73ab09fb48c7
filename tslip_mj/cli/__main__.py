"""`python -m tslip_mj.cli`: the same as the `tslip` command."""

import sys

from .main import main

sys.exit(main())
