import sys

from hairsketch.cli import main

sys.exit(main())
