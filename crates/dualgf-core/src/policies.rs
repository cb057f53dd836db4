//! The planning baselines as per-environment policies of the navigation tasks.

use dualgf_sim::navigation::NavigationEnv;

use crate::EnvPolicy;
use crate::baselines::{PotentialField, PrmPlanner};

impl EnvPolicy<NavigationEnv> for PrmPlanner {
    fn act(&mut self, env: &NavigationEnv, action: &mut [f32]) {
        let v = PrmPlanner::act(self, env.checker(), env.agent(), env.goal());
        action.copy_from_slice(&v);
    }
}

impl EnvPolicy<NavigationEnv> for PotentialField {
    fn act(&mut self, env: &NavigationEnv, action: &mut [f32]) {
        let v = PotentialField::act(self, env.checker(), env.agent(), env.goal());
        action.copy_from_slice(&v);
    }
}
