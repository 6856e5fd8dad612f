"""``ground`` / ``python -m ground``: the operator's command line."""

from ground.cli import app


def main() -> None:
    app()


if __name__ == "__main__":
    main()
