from featherstar.cli import run

run()
