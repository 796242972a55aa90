"""Catalog entries of the forest datasets read in their published layouts: ROVER, FoMo, TartanAir's forest
environments, BotanicGarden, FinnForest (see docs/datasets.md for each layout)."""

from __future__ import annotations

from harness.datasets.catalog_entry import CatalogEntry, Environment

#: TartanAir v1 archives, one per environment and difficulty (the AirLab bucket the dataset's tools download from)
TARTANAIR_BUCKET = ("https://airlab-cloud.andrew.cmu.edu:8080/swift/v1/AUTH_ac8533a83cff4d48bc8c608ad222d330/"
                    "tartanair")
TARTANAIR_FPS = 10.0  # TartanAir publishes no frame rate; the harness's assumption (t = index / 10 Hz)

_ROVER_HOW = (
    "Download a recording (<location>_<date>.zip) and the calibration archive from the ROVER page "
    "(https://iis-esslingen.github.io/rover/), extract both side by side, then `harness dataset prepare rover "
    "--sequence NAME --from RECORDING_FOLDER [--camera d435i|picam|t265_left|t265_right]` (default d435i)."
)
_FOMO_HOW = (
    "Copy one recording from the public bucket: `aws s3 sync --no-sign-request "
    "s3://fomo-dataset/data/<deployment>/<recording>/ REC --exclude '*' --include 'zedx_left/*' "
    "--include 'zedx_right/*' --include 'calib/*' --include gt.txt`, then `harness dataset prepare fomo "
    "--sequence NAME --from REC [--camera zedx_right]`."
)
_TARTANAIR_HOW = (
    "`harness dataset fetch {name}` ({env}/Easy/image_left.zip), or download it yourself and `harness dataset "
    "prepare {name} --from image_left.zip`; the first trajectory (P000) is read, assuming 10 Hz."
)
_BOTANIC_HOW = (
    "Download a sequence's image archive (imagezip) from the BotanicGarden page (OneDrive links; more sequences "
    "on request), extract it so that the camera folders c4a3a4/ ... and <seq>_time_gray.txt / _time_color.txt "
    "sit in one folder, put the dataset repository's calib/ folder and the sequence's ground truth beside it, then "
    "`harness dataset prepare botanic_garden --sequence 1005_00 --from FOLDER [--camera rgb_left]`."
)
_FINN_HOW = (
    "Download a sequence of Forest_dataset/RectifiedData/RectifiedImageFormat from Fairdata "
    "(https://etsin.fairdata.fi/dataset/06926f4b-b36a-4d6e-873c-aa3e7d84ab49), extract it, then `harness dataset "
    "prepare finnforest --sequence S01 --from S01_13Hz [--camera cam3]`."
)


def _tartanair(env: str, description: str, name: str | None = None,
               environment: Environment = "simulated_forest") -> CatalogEntry:
    name = name or f"tartanair_{env}"
    return CatalogEntry(
        name=name, description=description, environment=environment, format="tartanair",
        source="https://theairlab.org/tartanair-dataset/", url=f"{TARTANAIR_BUCKET}/{env}/Easy/image_left.zip",
        how_to_get=_TARTANAIR_HOW.format(name=name, env=env), fps=TARTANAIR_FPS, resolution=(640, 480),
        ground_truth="exact (simulated, NED converted)", reader_options={"fps": TARTANAIR_FPS},
    )


FOREST_ENTRIES: list[CatalogEntry] = [
    CatalogEntry(
        name="rover",
        environment="mixed",
        description="ROVER garden/park/campus recordings, every season, day to night", format="rover",
        source="https://iis-esslingen.github.io/rover/ (bring your own)", how_to_get=_ROVER_HOW, fps=30,
        resolution=(640, 480), ground_truth="total station, positions only",
    ),
    CatalogEntry(
        name="fomo",
        environment="forest",
        description="FoMo, Foret Montmorency boreal forest, the same routes over a year", format="fomo",
        source="https://fomo.norlab.ulaval.ca/ (bring your own)", how_to_get=_FOMO_HOW, fps=10,
        resolution=(1920, 1200), ground_truth="PPK-GNSS, positions only (EPSG:2949)",
    ),
    _tartanair("seasonsforest", "TartanAir seasonsforest (simulated forest), Easy P000"),
    # a shorter name than tartanair_<env>: it keeps `harness datasets` within 100 columns
    _tartanair("seasonsforest_winter", "TartanAir seasonsforest_winter (simulated snowy forest), Easy P000",
               "tartanair_winter"),
    _tartanair("gascola", "TartanAir gascola (simulated forest trail), Easy P000"),
    CatalogEntry(
        name="botanic_garden",
        environment="mixed",
        description="BotanicGarden, woods and riversides, DALSA grey/RGB stereo",
        format="botanic_garden", source="https://github.com/robot-pesg/BotanicGarden (bring your own)",
        how_to_get=_BOTANIC_HOW, fps=40, resolution=(1920, 1200),
        ground_truth="lidar map localisation (VLP16 frame; extrinsics applied)",
    ),
    CatalogEntry(
        name="finnforest",
        environment="forest",
        description="FinnForest, boreal forest loops, rectified stereo", format="finnforest",
        source="https://etsin.fairdata.fi/dataset/06926f4b-b36a-4d6e-873c-aa3e7d84ab49 (bring your own)",
        how_to_get=_FINN_HOW, fps=13, resolution=(1920, 1200), ground_truth="GNSS-INS poses by index",
    ),
]
