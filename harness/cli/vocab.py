"""CLI: `harness vocab build|default`, the DBoW2 vocabularies of the ORB systems."""

from __future__ import annotations

from pathlib import Path

import typer

from harness.cli.options import options_named, out_option


def vocab_build(
    images: list[str] = typer.Option(..., "--images", help="Image files, directories, datasets (repeatable)."),
    k: int = typer.Option(10, "--k", help="Branching factor."),
    levels: int = typer.Option(5, "--levels", help="Depth L (ORB-SLAM needs L >= 5)."),
    out: Path = out_option(..., "Output vocabulary file (.txt)."),
    max_images: int = typer.Option(300, "--max-images", help="Sub-sample to at most this many images."),
    features: int = typer.Option(1000, "--features", help="ORB features per training image."),
) -> None:
    """Train a DBoW2 text vocabulary on ORB descriptors (hierarchical k-means, Hamming distance)."""
    from harness.cli.progress import ProgressDisplay
    from harness.vocab import build_vocabulary

    named = {"k": "--k", "levels": "--levels", "max_images": "--max-images", "n_features": "--features"}
    with options_named(named), ProgressDisplay() as display:
        result = build_vocabulary(images, k=k, levels=levels, out=out, max_images=max_images,
                                  n_features=features, progress=display)  # fmt: skip
    typer.echo(
        f"wrote {result.path}: k={result.k} L={result.levels}, {result.n_words} words ({result.n_nodes} nodes) "
        f"from {result.n_descriptors} descriptors of {result.n_images} images; sha256 {result.sha256}"
    )


def vocab_default() -> None:
    """Print the default vocabulary's path and sha256, building it on first use."""
    from harness.cli.progress import ProgressDisplay
    from harness.vocab import default_vocabulary, vocabulary_info

    with ProgressDisplay() as display:
        path = default_vocabulary(progress=display)
    info = vocabulary_info(path)
    typer.echo(f"{info['path']} k={info['k']} L={info['levels']} sha256 {info['sha256']}")


def register(app: typer.Typer) -> None:
    """Add this area's commands to the root app."""
    vocab_app = typer.Typer(help="ORB vocabularies (DBoW2 text) for ORB-SLAM.", no_args_is_help=True)
    vocab_app.command("build")(vocab_build)
    vocab_app.command("default")(vocab_default)
    app.add_typer(vocab_app, name="vocab")
