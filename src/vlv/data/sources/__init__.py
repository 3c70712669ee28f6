"""The video sources: what makes the videos a frame store is built from.

- `interaction`: random-action data in E_train (`generate_interaction`);
- `tours`: V_syn shortest-path tours with 20% random actions, 4 views (`generate_syn`), their routes
  planned by `planner`;
- `walkthrough`: .mp4 house tours filmed like a person, the YouTube stand-in (`generate_walkthrough`),
  the camera track from `videographer`, the files written by `videofile`;
- `fetch`: real video links -> files with yt-dlp, then ingestion (`python -m vlv.data.sources.fetch`).

Nothing is imported here, so that a worker process pays only for the source it runs.
"""
