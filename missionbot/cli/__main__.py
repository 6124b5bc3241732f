import sys

from missionbot.cli.main import main

sys.exit(main())
