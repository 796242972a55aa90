"""One named dataset of the catalog (:mod:`harness.catalog.named`): where it comes from, how it is read, what
it provides. Its own module, so the modules that declare entries (the forest datasets, the synthetic ones) import
it without loading the catalog."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

#: What a dataset films: ``forest`` (under or among trees), ``simulated_forest`` (a forest rendered by a game
#: engine, the paper's Unreal data), ``structured_outdoor`` (roads, streets, buildings), ``structured_indoor``
#: (rooms, offices, halls), ``mixed`` (recordings of several of these, e.g. garden, park and campus).
Environment = Literal["forest", "simulated_forest", "structured_outdoor", "structured_indoor", "mixed"]
STRUCTURED_ENVIRONMENTS: frozenset[str] = frozenset({"structured_outdoor", "structured_indoor"})


class CatalogEntry(BaseModel):
    """One named dataset: where it comes from, how it is read, what it provides."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    description: str
    environment: Environment = Field(description="What the dataset films (:data:`Environment`).")
    paper_name: str | None = Field(
        None, description="How the paper (Garforth & Webb 2019, Table I) names it, as an experiment's "
        "`study.analogues` values do; None for a dataset the paper did not use."
    )
    format: str | None = Field(description="Reader format (see FORMATS), 'synthetic', or None = detected.")
    source: str = Field(description="Home page or 'bring your own'.")
    url: str | None = Field(None, description="Direct download URL used by fetch_dataset.")
    sha256: str | None = Field(None, description="Published checksum of the download, when known.")
    how_to_get: str = Field("", description="What to download and how to prepare it.")
    calibration: str | None = Field(None, description="Stem of a calibrations/*.yaml file used when the data has none.")
    fps: float = Field(gt=0, description="Nominal frame rate, Hz (paper Table I).")
    resolution: tuple[int, int] = Field(description="Width, height in pixels (paper Table I).")
    ground_truth: str = Field("none", description="What ground truth exists (none, mocap, GPS, ...).")
    gps: bool = False
    default_crop: str = Field("none", description="Crop applied by open_sequence unless crop= is given.")
    storage: str | None = Field(None, description="Folder under the data root (default: the name).")
    split: Literal["before", "after"] | None = Field(
        None, description="Keep frames before / after the canopy-entry time (canopy_entry_s, seconds from start)."
    )
    reader_options: dict[str, Any] = Field(default_factory=dict)

    @property
    def folder(self) -> str:
        return self.storage or self.name

    @property
    def generated(self) -> bool:
        """True for an entry the procedural generator renders (format 'synthetic')."""
        return self.format == "synthetic"

    @property
    def bring_your_own(self) -> bool:
        return self.url is None and not self.generated
