from suav_sitl.cli import entry

entry()
