"""calibrations of the pore-scale deposition rule to an experiment, and their predictions at
other injection rates

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-18 10:00:00
"""
import sqlalchemy as sa
from alembic import op

revision = '0008'
down_revision = '0007'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        'calibrations',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('name', sa.String(length=200), nullable=False),
        sa.Column('experiment_id', sa.Integer(), nullable=False),
        sa.Column('owner_id', sa.Integer(), nullable=True),
        sa.Column('status', sa.String(length=16), nullable=False),
        sa.Column('error', sa.Text(), nullable=True),
        sa.Column('request', sa.JSON(), nullable=False),
        sa.Column('target', sa.JSON(), nullable=False),
        sa.Column('points', sa.JSON(), nullable=False),
        sa.Column('confirm_simulation_id', sa.Integer(), nullable=True),
        sa.Column('result', sa.JSON(), nullable=True),
        sa.Column('prediction', sa.JSON(), nullable=True),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
        sa.ForeignKeyConstraint(['confirm_simulation_id'], ['simulations.id'],
                                ondelete='SET NULL'),
        sa.ForeignKeyConstraint(['experiment_id'], ['experiments.id'], ondelete='CASCADE'),
        sa.ForeignKeyConstraint(['owner_id'], ['users.id'], ondelete='SET NULL'),
        sa.PrimaryKeyConstraint('id'),
    )
    with op.batch_alter_table('calibrations', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_calibrations_experiment_id'), ['experiment_id'],
                              unique=False)
        batch_op.create_index(batch_op.f('ix_calibrations_owner_id'), ['owner_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_calibrations_status'), ['status'], unique=False)
    op.create_table(
        'calibration_predictions',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('calibration_id', sa.Integer(), nullable=False),
        sa.Column('experiment_id', sa.Integer(), nullable=True),
        sa.Column('owner_id', sa.Integer(), nullable=True),
        sa.Column('rate_m3_s', sa.Float(), nullable=False),
        sa.Column('status', sa.String(length=16), nullable=False),
        sa.Column('error', sa.Text(), nullable=True),
        sa.Column('groups', sa.JSON(), nullable=False),
        sa.Column('simulation_id', sa.Integer(), nullable=True),
        sa.Column('result', sa.JSON(), nullable=True),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
        sa.ForeignKeyConstraint(['calibration_id'], ['calibrations.id'], ondelete='CASCADE'),
        sa.ForeignKeyConstraint(['experiment_id'], ['experiments.id'], ondelete='SET NULL'),
        sa.ForeignKeyConstraint(['owner_id'], ['users.id'], ondelete='SET NULL'),
        sa.ForeignKeyConstraint(['simulation_id'], ['simulations.id'], ondelete='SET NULL'),
        sa.PrimaryKeyConstraint('id'),
    )
    with op.batch_alter_table('calibration_predictions', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_calibration_predictions_calibration_id'),
                              ['calibration_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_calibration_predictions_owner_id'), ['owner_id'],
                              unique=False)
        batch_op.create_index(batch_op.f('ix_calibration_predictions_status'), ['status'],
                              unique=False)


def downgrade() -> None:
    op.drop_table('calibration_predictions')
    op.drop_table('calibrations')
