import sys

from ethogram.cli import main

sys.exit(main())
