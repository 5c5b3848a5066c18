"""`python -m uwscene ...`: the same as the `uwscene` console script."""
from .cli import console_main

console_main()
