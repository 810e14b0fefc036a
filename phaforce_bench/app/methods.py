"""`phaforce-bench methods`: the registered methods, their table labels, classes and where each is declared."""


def add_arguments(p):
    pass


def main(args):
    from phaforce_bench.core.registry import METHODS

    print("| method | label (tables) | class | declared by |\n|---|---|---|---|")
    for name in METHODS.names():
        cls = METHODS.get(name)
        print(f"| {name} | {cls.label} | `{cls.__module__}.{cls.__qualname__}` | "
              f"{METHODS.reference(name) or 'register_method (this process)'} |")
