//! The suite's action and service endpoints on ros2-client: the
//! `navigate_to_pose` action server (`nav2_msgs/action/NavigateToPose`) and
//! service servers such as `hgq/get_plan` (`nav_msgs/srv/GetPlan`), with the QoS
//! rclpy and rclcpp use for them, and names resolved like topics (namespace,
//! remapping). What a goal or a request means is decided by the cores
//! (`hgq_core::mission::navigate`, [`crate::inputs`]); this file only moves it.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use hgq_msgs::nav2_msgs::{
    NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult, NAVIGATE_TO_POSE,
};
use ros2_client::action::{ActionServerQosPolicies, AsyncActionServer, ExecutingGoalHandle};
pub use ros2_client::action::{CancelHandle, GoalEndStatus, NewGoalHandle};
use ros2_client::qos::{Durability, History};
use ros2_client::{ActionTypeName, Message, Name, Server, ServiceMapping, ServiceTypeName};

use crate::node::{HgqNode, Kept, NodeError};
use crate::qos;

/// rclcpp / rclpy's service QoS (`rmw_qos_profile_services_default`): reliable,
/// volatile, keep last 10.
pub fn service_qos() -> qos::QosProfile {
    qos::reliable(10)
}

/// rcl_action's QoS: services and feedback as [`service_qos`], the goal status
/// reliable + transient local, keep last 1.
pub fn action_qos() -> ActionServerQosPolicies {
    ActionServerQosPolicies {
        goal_service: service_qos(),
        result_service: service_qos(),
        cancel_service: service_qos(),
        feedback_publisher: service_qos(),
        status_publisher: qos::reliable(1)
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 }),
    }
}

fn dds<E: std::fmt::Debug>(e: E) -> NodeError {
    NodeError::Dds(format!("{e:?}"))
}

fn resolved_name(node: &HgqNode, name: &str) -> Result<Name, NodeError> {
    let fqn = node.resolve_topic(name)?;
    Name::parse(&fqn).map_err(dds)
}

/// A service server for `Req` / `Resp` of ROS type `package/srv/name` on `name`
/// (resolved in the node's namespace, remapped). It keeps the node's DDS
/// participant alive until it is dropped ([`Kept`]).
pub fn service_server<Req, Resp>(
    node: &HgqNode,
    name: &str,
    package: &str,
    type_name: &str,
) -> Result<Kept<Server<Req, Resp>>, NodeError>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let n = resolved_name(node, name)?;
    let t = ServiceTypeName::new(package, type_name);
    let server = node
        .with_ros2_node(|r| {
            r.create_server::<Req, Resp>(
                ServiceMapping::Enhanced,
                &n,
                &t,
                service_qos(),
                service_qos(),
            )
        })?
        .map_err(dds)?;
    node.kept(server)
}

type NavServer =
    AsyncActionServer<NavigateToPoseGoal, NavigateToPoseResult, NavigateToPoseFeedback>;

/// A goal being run: its handle for feedback and the result.
pub type NavHandle = ExecutingGoalHandle<NavigateToPoseGoal>;

/// What arrived on the action.
pub enum NavEvent {
    /// A new goal, to be taken or refused with [`NavigateServer::start`].
    Goal(NewGoalHandle<NavigateToPoseGoal>, NavigateToPoseGoal),
    /// A cancel request; answer it with [`NavigateServer::cancel`].
    Cancel(CancelHandle),
}

/// How long a finished goal waits for its client's result request.
const RESULT_WAIT: Duration = Duration::from_secs(30);

/// The `navigate_to_pose` action server. Every goal is accepted and executed;
/// one the core refuses ends at once as aborted with its error code and message
/// (a client sees the reason, which a rejection cannot carry). The results go out
/// on tasks of their own, since ros2-client answers a result only once the client
/// has asked for it. Close it with [`NavigateServer::close`] before the node:
/// that ends those tasks, so no reader of the action outlives the participant.
pub struct NavigateServer {
    server: Arc<Kept<NavServer>>,
    results: Mutex<tokio::task::JoinSet<()>>,
}

impl NavigateServer {
    /// The action server on `name` (e.g. `navigate_to_pose`), resolved in the
    /// node's namespace.
    pub fn new(node: &HgqNode, name: &str) -> Result<Self, NodeError> {
        let n = resolved_name(node, name)?;
        let t = ActionTypeName::new(NAVIGATE_TO_POSE.0, NAVIGATE_TO_POSE.1);
        let server = node
            .with_ros2_node(|r| {
                r.create_action_server::<NavigateToPoseGoal, NavigateToPoseResult, NavigateToPoseFeedback>(
                    ServiceMapping::Enhanced,
                    &n,
                    &t,
                    action_qos(),
                )
            })?
            .map_err(dds)?;
        Ok(NavigateServer {
            server: Arc::new(node.kept(AsyncActionServer::new(server))?),
            results: Mutex::new(tokio::task::JoinSet::new()),
        })
    }

    /// Ends the result tasks still waiting for their client (their goals have
    /// ended; a client asking later gets no answer) and drops the server.
    pub async fn close(self) {
        let mut tasks = self
            .results
            .into_inner()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        tasks.shutdown().await;
    }

    /// The next goal or cancel request. Cancel-safe: a request is taken from DDS
    /// and returned in the same poll.
    pub async fn next(&self) -> Result<NavEvent, NodeError> {
        tokio::select! {
            g = self.server.receive_new_goal() => {
                let h = g.map_err(dds)?;
                let goal = self.server.get_new_goal(h.clone()).unwrap_or_default();
                Ok(NavEvent::Goal(h, goal))
            }
            c = self.server.receive_cancel_request() => Ok(NavEvent::Cancel(c.map_err(dds)?)),
        }
    }

    /// Accepts and starts executing a goal.
    pub async fn start(
        &self,
        h: NewGoalHandle<NavigateToPoseGoal>,
    ) -> Result<NavHandle, NodeError> {
        let accepted = self.server.accept_goal(h).await.map_err(dds)?;
        self.server
            .start_executing_goal(accepted)
            .await
            .map_err(dds)
    }

    /// Publishes feedback for a running goal.
    pub async fn feedback(&self, h: NavHandle, f: NavigateToPoseFeedback) -> Result<(), NodeError> {
        self.server.publish_feedback(h, f).await.map_err(dds)
    }

    /// Answers a cancel request: `goal` is cancelled when the request names it.
    /// Returns whether it did.
    pub async fn cancel(
        &self,
        c: &CancelHandle,
        goal: Option<&NavHandle>,
    ) -> Result<bool, NodeError> {
        let hit = goal.filter(|g| c.contains_goal(&g.goal_id()));
        self.server
            .respond_to_cancel_requests(c, hit.iter().map(|g| g.goal_id()))
            .await
            .map_err(dds)?;
        Ok(hit.is_some())
    }

    /// Ends a goal with `status` and `result`, on a task of its own that waits
    /// (at most 30 s) for the client's result request.
    pub fn finish(&self, h: NavHandle, status: GoalEndStatus, result: NavigateToPoseResult) {
        let server = Arc::clone(&self.server);
        let mut tasks = self
            .results
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        // Forget the ones done.
        while tasks.try_join_next().is_some() {}
        tasks.spawn(async move {
            let _ =
                tokio::time::timeout(RESULT_WAIT, server.send_result_response(h, status, result))
                    .await;
        });
    }
}
