"""`phaforce-bench methods`: the registered methods, their classes and where each is declared."""


def add_arguments(p):
    pass


def main(args):
    from phaforce_bench.core.registry import METHODS

    print("| method | class | declared by |\n|---|---|---|")
    for name in METHODS.names():
        cls = METHODS.get(name)
        print(f"| {name} | `{cls.__module__}.{cls.__qualname__}` | {METHODS.reference(name) or 'register_method (this process)'} |")
