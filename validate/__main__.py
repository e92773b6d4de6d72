try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while partival starts: nothing ran yet
    raise SystemExit(130) from None

raise SystemExit(main())
