"""Perception: the object point cloud D from the rig's depth cameras (paper Appx. A.3.2).

Per-view masks (:mod:`.masks`: segmentation in simulation, depth clustering as the hardware default),
fusion, shape-from-silhouette filtering, voxel down-sampling, outlier removal and fixed-N sampling
(:mod:`.cloud`). Uses the hardware interfaces and types only.
"""

from .cloud import (
    ObjectCloud,
    ObjectCloudConfig,
    capture_views,
    farthest_point_sampling,
    object_point_cloud,
    object_rois,
    perceive_object,
    sample_fixed,
    silhouette_filter,
)
from .masks import DepthClusterConfig, DepthClusterMasks, MaskProvider, SegmentationMasks

__all__ = [
    "DepthClusterConfig", "DepthClusterMasks", "MaskProvider", "ObjectCloud", "ObjectCloudConfig",
    "SegmentationMasks", "capture_views", "farthest_point_sampling", "object_point_cloud", "object_rois",
    "perceive_object", "sample_fixed", "silhouette_filter",
]
