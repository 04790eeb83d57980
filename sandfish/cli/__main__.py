import sys

from sandfish.cli import main

sys.exit(main())
