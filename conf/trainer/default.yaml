# Lightning Trainer arguments shared by every LightningModule (inverse model, learners, BC).
accelerator: auto         # cpu here; gpu where present
devices: auto             # several GPUs: trainer.devices=4 trainer.strategy=ddp
strategy: auto
precision: 32-true        # 16-mixed / bf16-mixed on a GPU
log_every_n_steps: 10
enable_progress_bar: true
